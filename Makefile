# Tessera: one non-recursive build.
#
#   make                 bin/tessera (optimised, portable x86-64 with runtime AVX2 dispatch)
#   make test            unit tests, end-to-end tests, reference images, then the same
#                        suite under AddressSanitizer + UndefinedBehaviorSanitizer
#   make test-fast       the suite once, optimised build only
#   make V=asan          the sanitizer build in build/asan/
#   make V=tsan          a ThreadSanitizer build in build/tsan/ (not run by make test:
#                        libzmq is not built with it, so its I/O threads' copies show up)
#   make bench           benchmark programs (bench/), never run by the tests
#   make fuzz-run        fuzz the protocol decoder, the PLY reader, the scene parser and
#                        its JSON form, FUZZ_SECONDS each (clang + libFuzzer)
#   make format-check    fails if clang-format (.clang-format) would change a C file
#   make format          reformats them
#   make install         bin/tessera, its tools, man page, bash completion and systemd
#                        units under $(DESTDIR)$(PREFIX) (PREFIX=/usr/local by default;
#                        V=asan installs that build); make uninstall removes them
#   make clean
#
# Dependencies by pkg-config: libxml-2.0, jansson, libpng, libzmq, libsodium.

V ?= release
CC ?= gcc
PKG_CONFIG ?= pkg-config
PKGS := libxml-2.0 jansson libpng libzmq libsodium

ifeq ($(V),asan)
OUT := build/asan
BINDIR := $(OUT)/bin
OPTFLAGS := -O1 -g -fno-math-errno -fno-omit-frame-pointer -fsanitize=address,undefined \
            -fno-sanitize-recover=all
else ifeq ($(V),tsan)
OUT := build/tsan
BINDIR := $(OUT)/bin
OPTFLAGS := -O1 -g -fno-math-errno -fno-omit-frame-pointer -fsanitize=thread
else ifeq ($(V),release)
OUT := build/release
BINDIR := bin
OPTFLAGS := -O2 -g -fno-math-errno
else
$(error V must be release, asan or tsan)
endif

# Baseline x86-64 for everything; the ray kernels also get AVX2 and AVX-512
# builds (files *_avx2.c, *_avx512.c) chosen at run time by CPUID, so the same
# binary runs on any x86-64 worker of a farm.
WARN := -Wall -Wextra -Werror -Wshadow -Wstrict-prototypes -Wmissing-prototypes \
        -Wvla -Wformat=2 -Wno-format-nonliteral
PKG_CFLAGS := $(shell $(PKG_CONFIG) --cflags $(PKGS))
PKG_LIBS := $(shell $(PKG_CONFIG) --libs $(PKGS))
CFLAGS_ALL := -std=c11 -D_GNU_SOURCE -I. $(WARN) $(OPTFLAGS) -pthread -MMD -MP \
              $(PKG_CFLAGS) $(CFLAGS)
LDLIBS_ALL := $(PKG_LIBS) -lm -pthread $(LDLIBS)
ISA_AVX2 := -mavx2 -mfma -mbmi -mbmi2 -mlzcnt -mpopcnt
ISA_AVX512 := $(ISA_AVX2) -mavx512f -mavx512vl -mavx512dq -mavx512bw

BASE_SRC := $(wildcard base/*.c)
CORE_SRC := $(wildcard core/*.c)
PROTO_SRC := $(wildcard proto/*.c)
COORD_SRC := $(wildcard coordinator/*.c)
WORKER_SRC := $(wildcard worker/*.c)
CMD_SRC := $(wildcard cmd/*.c)
LIB_SRC := $(BASE_SRC) $(CORE_SRC) $(PROTO_SRC) $(COORD_SRC) $(WORKER_SRC)
LIB_OBJ := $(LIB_SRC:%.c=$(OUT)/%.o)
CMD_OBJ := $(CMD_SRC:%.c=$(OUT)/%.o)
LIB := $(OUT)/libtessera.a

TEST_SRC := $(wildcard tests/test_*.c)
TEST_BIN := $(TEST_SRC:tests/%.c=$(OUT)/tests/%)
TOOL_SRC := $(wildcard tools/*.c)
TOOL_BIN := $(TOOL_SRC:tools/%.c=$(BINDIR)/tessera-%)
BENCH_SRC := $(wildcard bench/*.c)
BENCH_BIN := $(BENCH_SRC:bench/%.c=$(OUT)/bench/%)

all: $(BINDIR)/tessera $(TOOL_BIN) scenes

$(OUT)/%_avx2.o: %_avx2.c
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS_ALL) $(ISA_AVX2) -c -o $@ $<

$(OUT)/%_avx512.o: %_avx512.c
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS_ALL) $(ISA_AVX512) -c -o $@ $<

$(OUT)/%.o: %.c
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS_ALL) -c -o $@ $<

# The per-pixel loops of the coordinator's film, the decoder's pixel check and
# the worker's clamp are written branch-free so they vectorise, but gcc 12's
# -O2 cost model ("very cheap") vectorises no loop of unknown trip count: these
# files get -O3's model (loops only; the results are the same bits).
VEC_OBJ := $(OUT)/core/film.o $(OUT)/proto/msg.o $(OUT)/worker/worker.o
$(VEC_OBJ): CFLAGS_ALL += -fvect-cost-model=dynamic

$(LIB): $(LIB_OBJ)
	@mkdir -p $(dir $@)
	rm -f $@
	ar rcs $@ $^

$(BINDIR)/tessera: $(CMD_OBJ) $(LIB)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS_ALL) -o $@ $(CMD_OBJ) $(LIB) $(LDLIBS_ALL)

$(BINDIR)/tessera-%: $(OUT)/tools/%.o $(LIB)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS_ALL) -o $@ $< $(LIB) $(LDLIBS_ALL)

$(OUT)/tests/%: $(OUT)/tests/%.o $(LIB)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS_ALL) -o $@ $< $(LIB) $(LDLIBS_ALL)

$(OUT)/bench/%: $(OUT)/bench/%.o $(LIB)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS_ALL) -o $@ $< $(LIB) $(LDLIBS_ALL)

# The project's own scenes: meshes made by the project's generator, and each XML scene
# in the course's 2025 JSON form beside it (tessera convert; tests/e2e_json.sh checks
# that both forms render the same bytes).
SCENE_PLY := scenes/meshes/knot.ply scenes/meshes/terrain.ply scenes/meshes/blob.ply
SCENE_JSON := $(patsubst %.xml,%.json,$(wildcard scenes/*.xml))
scenes: $(SCENE_PLY) $(SCENE_JSON)
scenes/%.json: scenes/%.xml $(BINDIR)/tessera
	$(BINDIR)/tessera convert $< $@
scenes/meshes/%.ply: bin/tessera-meshgen
	@mkdir -p $(dir $@)
	bin/tessera-meshgen $* $@

# a hostile peer and a thread freezer for tests/e2e_faults.sh
PEER_BIN := $(OUT)/tests/evil_peer $(OUT)/tests/freeze_thread
tests: $(TEST_BIN) $(PEER_BIN) $(BINDIR)/tessera $(TOOL_BIN)

bench: $(BENCH_BIN) $(BINDIR)/tessera

# The suite, once per build variant. tests/run.sh runs every unit-test binary
# with a timeout, then the end-to-end scripts, then the reference images.
test-fast: all tests
	tests/run.sh $(OUT) $(BINDIR)

test: test-fast
	$(MAKE) V=asan tests
	TESSERA_SANITIZE=1 tests/run.sh build/asan build/asan/bin

# libFuzzer (clang only) on what reads outside input: the protocol codec (fuzz_msg), the PLY
# reader (fuzz_ply), the scene parser with commit and a pixel of every camera (fuzz_scene)
# and the JSON form with its conversions (fuzz_json). fuzz builds them into build/fuzz/;
# fuzz-run seeds each corpus (every message type's valid encoding; the PLY, XML and JSON
# files of tests/data and scenes), fuzzes each for FUZZ_SECONDS and prints libFuzzer's
# final stats lines (the logs and any crash input stay in build/fuzz/).
FUZZ_CC ?= clang
FUZZ_SECONDS ?= 30
FUZZ_DIR := build/fuzz
FUZZ_SRC := proto/msg.c proto/wire.c base/diag.c base/xmalloc.c
FUZZ_CFLAGS := -std=c11 -D_GNU_SOURCE -I. $(WARN) -g -O1 -fno-math-errno -fno-sanitize-recover=all \
               $(shell $(PKG_CONFIG) --cflags libsodium)
FUZZ_LIBS := $(shell $(PKG_CONFIG) --libs libsodium) -lm
FUZZ_DEPS := $(FUZZ_SRC) $(wildcard proto/*.h base/*.h)
# the tracer core, instrumented, for fuzz_ply, fuzz_scene and fuzz_json
FUZZ_CORE_OBJ := $(BASE_SRC:%.c=$(FUZZ_DIR)/obj/%.o) $(CORE_SRC:%.c=$(FUZZ_DIR)/obj/%.o)
FUZZ_CORE_FLAGS := $(FUZZ_CFLAGS) $(PKG_CFLAGS) -pthread -fsanitize=fuzzer-no-link,address,undefined

fuzz: $(FUZZ_DIR)/fuzz_msg $(FUZZ_DIR)/fuzz_seeds $(FUZZ_DIR)/fuzz_ply $(FUZZ_DIR)/fuzz_scene \
      $(FUZZ_DIR)/fuzz_json

$(FUZZ_DIR)/fuzz_msg: tests/fuzz_msg.c $(FUZZ_DEPS)
	@mkdir -p $(dir $@)
	$(FUZZ_CC) $(FUZZ_CFLAGS) -fsanitize=fuzzer,address,undefined -o $@ $< $(FUZZ_SRC) $(FUZZ_LIBS)

$(FUZZ_DIR)/fuzz_seeds: tests/fuzz_seeds.c $(FUZZ_DEPS)
	@mkdir -p $(dir $@)
	$(FUZZ_CC) $(FUZZ_CFLAGS) -fsanitize=address,undefined -o $@ $< $(FUZZ_SRC) $(FUZZ_LIBS)

$(FUZZ_DIR)/obj/%_avx2.o: %_avx2.c $(wildcard base/*.h core/*.h core/*.inc)
	@mkdir -p $(dir $@)
	$(FUZZ_CC) $(FUZZ_CORE_FLAGS) $(ISA_AVX2) -c -o $@ $<

$(FUZZ_DIR)/obj/%_avx512.o: %_avx512.c $(wildcard base/*.h core/*.h core/*.inc)
	@mkdir -p $(dir $@)
	$(FUZZ_CC) $(FUZZ_CORE_FLAGS) $(ISA_AVX512) -c -o $@ $<

$(FUZZ_DIR)/obj/%.o: %.c $(wildcard base/*.h core/*.h core/*.inc)
	@mkdir -p $(dir $@)
	$(FUZZ_CC) $(FUZZ_CORE_FLAGS) -c -o $@ $<

$(FUZZ_DIR)/fuzz_ply $(FUZZ_DIR)/fuzz_scene $(FUZZ_DIR)/fuzz_json: $(FUZZ_DIR)/%: tests/%.c $(FUZZ_CORE_OBJ)
	@mkdir -p $(dir $@)
	$(FUZZ_CC) $(FUZZ_CORE_FLAGS) -fsanitize=fuzzer -o $@ $< $(FUZZ_CORE_OBJ) $(PKG_LIBS) -lm

# fuzz_one TARGET MAX_LEN SEED_FILES: one target's corpus, run and stats line
define fuzz_one
	@mkdir -p $(FUZZ_DIR)/corpus_$(1)
	@cp $(3) $(FUZZ_DIR)/corpus_$(1)/ 2>/dev/null || true
	@$(FUZZ_DIR)/fuzz_$(1) -max_total_time=$(FUZZ_SECONDS) -max_len=$(2) -timeout=10 \
	    -artifact_prefix=$(FUZZ_DIR)/$(1)- $(FUZZ_DIR)/corpus_$(1) 2>$(FUZZ_DIR)/fuzz_$(1).log; st=$$?; \
	    printf 'fuzz_$(1): '; grep '^Done ' $(FUZZ_DIR)/fuzz_$(1).log; \
	    if [ $$st -ne 0 ]; then tail -n 30 $(FUZZ_DIR)/fuzz_$(1).log; fi; exit $$st
endef

fuzz-run: fuzz
	@mkdir -p $(FUZZ_DIR)/corpus_msg
	$(FUZZ_DIR)/fuzz_seeds $(FUZZ_DIR)/corpus_msg
	$(call fuzz_one,msg,4096,)
	$(call fuzz_one,ply,16384,tests/data/*.ply)
	$(call fuzz_one,scene,16384,tests/data/*.xml scenes/*.xml)
	$(call fuzz_one,json,16384,tests/data/*.json scenes/*.json)

# The house style, kept by clang-format (.clang-format): every C file of the tree.
FORMAT_SRC = $(shell git ls-files '*.c' '*.h' '*.inc' 2>/dev/null)
CLANG_FORMAT ?= clang-format
format-check:
	@bad=0; for f in $(FORMAT_SRC); do \
	    $(CLANG_FORMAT) --dry-run -Werror "$$f" >/dev/null 2>&1 || { echo "not formatted: $$f"; bad=1; }; \
	done; if [ $$bad = 0 ]; then echo "format-check: $(words $(FORMAT_SRC)) files formatted"; fi; exit $$bad

format:
	$(CLANG_FORMAT) -i $(FORMAT_SRC)

# Installation, as a Debian package or an administrator lays it out: programs 0755, the
# rest 0644, under $(DESTDIR)$(PREFIX). The units name the program by its installed path,
# so their /usr/local/bin/tessera becomes $(PREFIX)/bin/tessera; systemd looks for units
# in both /usr/local/lib/systemd/system and /usr/lib/systemd/system. Installing builds
# nothing but the programs it installs (never scenes/, whose rules run bin/tessera).
PREFIX ?= /usr/local
INSTALL ?= install
INST_BIN = $(DESTDIR)$(PREFIX)/bin
INST_MAN1 = $(DESTDIR)$(PREFIX)/share/man/man1
INST_BASHCOMP = $(DESTDIR)$(PREFIX)/share/bash-completion/completions
INST_UNITS = $(DESTDIR)$(PREFIX)/lib/systemd/system
UNITS := contrib/systemd/tessera-worker@.service contrib/systemd/tessera-serve.service

install: $(BINDIR)/tessera $(TOOL_BIN)
	$(INSTALL) -d -m 0755 "$(INST_BIN)" "$(INST_MAN1)" "$(INST_BASHCOMP)" "$(INST_UNITS)"
	$(INSTALL) -m 0755 $(BINDIR)/tessera $(TOOL_BIN) "$(INST_BIN)/"
	$(INSTALL) -m 0644 man/tessera.1 "$(INST_MAN1)/tessera.1"
	$(INSTALL) -m 0644 contrib/bash-completion/tessera "$(INST_BASHCOMP)/tessera"
	for u in $(UNITS); do \
	    t="$(INST_UNITS)/$${u##*/}"; \
	    sed 's|/usr/local/bin/tessera|$(PREFIX)/bin/tessera|g' "$$u" >"$$t.tmp" && \
	    chmod 0644 "$$t.tmp" && mv -f "$$t.tmp" "$$t" || { rm -f "$$t.tmp"; exit 1; }; \
	done

uninstall:
	rm -f "$(INST_BIN)/tessera" $(TOOL_SRC:tools/%.c="$(INST_BIN)/tessera-%") \
	      "$(INST_MAN1)/tessera.1" "$(INST_BASHCOMP)/tessera" \
	      $(UNITS:contrib/systemd/%="$(INST_UNITS)/%")

clean:
	rm -rf build bin scenes/meshes $(SCENE_JSON)

# Objects are kept (make would remove those it made only on the way to a program): a
# build is then up to date by `make -q` (tests/e2e_install.sh asks before installing), and
# the next build recompiles only what changed.
.SECONDARY:

.PHONY: all clean test test-fast tests bench scenes fuzz fuzz-run format format-check install \
        uninstall

-include $(LIB_OBJ:.o=.d) $(CMD_OBJ:.o=.d) $(TEST_BIN:=.d) $(BENCH_BIN:=.d) \
         $(TOOL_SRC:%.c=$(OUT)/%.d)
