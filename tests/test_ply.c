/* tests/test_ply.c: the PLY reader against files built in memory (ascii, both binary
 * byte orders, every scalar type, extra properties and elements, hostile input), and
 * against the staged bunny when ../shared is present. */
#include <ctype.h>
#include <errno.h>
#include <float.h>
#include <stdarg.h>
#include <stdint.h>
#include <sys/resource.h>

#include "core/ply.h"
#include "tests/test.h"

/* Sanitizers whose shadow memory needs far more address space than an rlimit allows. */
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define TEST_UNDER_SHADOW_SANITIZER 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(memory_sanitizer) || \
    __has_feature(thread_sanitizer)
#define TEST_UNDER_SHADOW_SANITIZER 1
#endif
#endif
#ifndef TEST_UNDER_SHADOW_SANITIZER
#define TEST_UNDER_SHADOW_SANITIZER 0
#endif

/* ---------------------------------------------------------------- building files */

struct tb {
    unsigned char *p;
    size_t n, cap;
};

static void tb_put(struct tb *b, const void *s, size_t n)
{
    if (b->n + n > b->cap) {
        b->cap = (b->n + n) * 2 + 64;
        b->p = realloc(b->p, b->cap);
        if (!b->p)
            abort();
    }
    memcpy(b->p + b->n, s, n);
    b->n += n;
}

static void tb_printf(struct tb *b, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

static void tb_printf(struct tb *b, const char *fmt, ...)
{
    char tmp[4096];
    va_list ap;
    va_start(ap, fmt);
    int n = vsnprintf(tmp, sizeof tmp, fmt, ap);
    va_end(ap);
    if (n < 0 || (size_t)n >= sizeof tmp)
        abort();
    tb_put(b, tmp, (size_t)n);
}

static void tb_free(struct tb *b)
{
    free(b->p);
    memset(b, 0, sizeof *b);
}

enum { F_ASCII, F_LE, F_BE };

static const char *const FORMAT_NAME[] = {"ascii", "binary_little_endian", "binary_big_endian"};

static const char *const ALL_TYPES[] = {"char",   "int8",    "uchar",  "uint8",  "short", "int16",
                                        "ushort", "uint16",  "int",    "int32",  "uint",  "uint32",
                                        "float",  "float32", "double", "float64"};
static const char *const INT_TYPES[] = {"char",   "int8",   "uchar", "uint8", "short", "int16",
                                        "ushort", "uint16", "int",   "int32", "uint",  "uint32"};
#define NELEM(a) (sizeof(a) / sizeof((a)[0]))

/* Size in bytes of a PLY type name; *is_float tells float from integer. */
static int type_size(const char *t, int *is_float)
{
    *is_float = 0;
    if (!strcmp(t, "char") || !strcmp(t, "int8") || !strcmp(t, "uchar") || !strcmp(t, "uint8"))
        return 1;
    if (!strcmp(t, "short") || !strcmp(t, "int16") || !strcmp(t, "ushort") || !strcmp(t, "uint16"))
        return 2;
    if (!strcmp(t, "int") || !strcmp(t, "int32") || !strcmp(t, "uint") || !strcmp(t, "uint32"))
        return 4;
    *is_float = 1;
    if (!strcmp(t, "float") || !strcmp(t, "float32"))
        return 4;
    if (!strcmp(t, "double") || !strcmp(t, "float64"))
        return 8;
    abort();
}

static void tb_bytes_order(struct tb *b, uint64_t bits, int size, int be)
{
    unsigned char out[8];
    for (int i = 0; i < size; i++) {
        int shift = be ? 8 * (size - 1 - i) : 8 * i;
        out[i] = (unsigned char)(bits >> shift);
    }
    tb_put(b, out, (size_t)size);
}

/* Writes v as PLY type `t` in format `fmt` (ascii: the number and a space). */
static void tb_value(struct tb *b, int fmt, const char *t, double v)
{
    int is_float;
    int size = type_size(t, &is_float);
    if (fmt == F_ASCII) {
        if (is_float)
            tb_printf(b, "%.17g ", v);
        else
            tb_printf(b, "%lld ", (long long)v);
        return;
    }
    uint64_t bits;
    if (is_float && size == 4) {
        float f = (float)v;
        uint32_t u;
        memcpy(&u, &f, 4);
        bits = u;
    } else if (is_float) {
        memcpy(&bits, &v, 8);
    } else {
        bits = (uint64_t)(int64_t)v;
    }
    tb_bytes_order(b, bits, size, fmt == F_BE);
}

/* Raw 32-bit pattern (for NaN payloads and chosen first bytes). */
static void tb_u32(struct tb *b, int fmt, uint32_t bits)
{
    tb_bytes_order(b, bits, 4, fmt == F_BE);
}

static void tb_eol(struct tb *b, int fmt)
{
    if (fmt == F_ASCII)
        tb_put(b, "\n", 1);
}

/* The reference mesh: a pyramid of 5 vertices, 4 triangles and a quad (6 triangles). */
static const double PYR_V[5][3] = {{1, 2, 3}, {4, 5, 6}, {7, 8, 9}, {10, 11, 12}, {13, 14, 15}};
static const int PYR_F[5][4] = {
    {0, 1, 2, -1}, {0, 2, 3, -1}, {0, 3, 4, -1}, {0, 4, 1, -1}, {1, 4, 3, 2}};
static const uint32_t PYR_T[6][3] = {{0, 1, 2}, {0, 2, 3}, {0, 3, 4},
                                     {0, 4, 1}, {1, 4, 3}, {1, 3, 2}};

struct layout {
    int fmt;
    const char *xyz_type;                /* default float */
    const char *count_type, *index_type; /* default uchar int */
    const char *list_name;               /* default vertex_indices */
    int extra_vertex;   /* nx ny nz before x, double w between x and y, rgb + list after z */
    int extra_elements; /* material + edge elements before, camera element after */
    int extra_face;     /* uchar flags before the list, list of floats after it */
    int face_first;     /* face element before the vertex element */
    const char *eol;    /* header line terminator, default "\n" */
};

static void pyr_header_vertex(struct tb *b, const struct layout *L, const char *eol)
{
    const char *t = L->xyz_type ? L->xyz_type : "float";
    tb_printf(b, "element vertex 5%s", eol);
    if (L->extra_vertex)
        tb_printf(b, "property float nx%sproperty float ny%sproperty float nz%s", eol, eol, eol);
    tb_printf(b, "property %s x%s", t, eol);
    if (L->extra_vertex)
        tb_printf(b, "property double w%s", eol);
    tb_printf(b, "property %s y%sproperty %s z%s", t, eol, t, eol);
    if (L->extra_vertex)
        tb_printf(b,
                  "property uchar red%sproperty uchar green%sproperty uchar blue%s"
                  "property list uchar float uv%s",
                  eol, eol, eol, eol);
}

static void pyr_header_face(struct tb *b, const struct layout *L, const char *eol)
{
    tb_printf(b, "element face 5%s", eol);
    if (L->extra_face)
        tb_printf(b, "property uchar flags%s", eol);
    tb_printf(b, "property list %s %s %s%s", L->count_type ? L->count_type : "uchar",
              L->index_type ? L->index_type : "int", L->list_name ? L->list_name : "vertex_indices",
              eol);
    if (L->extra_face)
        tb_printf(b, "property list int float uv%s", eol);
}

static void pyr_body_vertex(struct tb *b, const struct layout *L)
{
    const char *t = L->xyz_type ? L->xyz_type : "float";
    for (int i = 0; i < 5; i++) {
        if (L->extra_vertex)
            for (int k = 0; k < 3; k++)
                tb_value(b, L->fmt, "float", 0.25 * k - 1.0);
        tb_value(b, L->fmt, t, PYR_V[i][0]);
        if (L->extra_vertex)
            tb_value(b, L->fmt, "double", 13.0); /* 0x0D bytes and friends */
        tb_value(b, L->fmt, t, PYR_V[i][1]);
        tb_value(b, L->fmt, t, PYR_V[i][2]);
        if (L->extra_vertex) {
            tb_value(b, L->fmt, "uchar", 10);
            tb_value(b, L->fmt, "uchar", 13);
            tb_value(b, L->fmt, "uchar", 255);
            tb_value(b, L->fmt, "uchar", i % 3); /* list of 0, 1 or 2 floats */
            for (int k = 0; k < i % 3; k++)
                tb_value(b, L->fmt, "float", 0.5 * k);
        }
        tb_eol(b, L->fmt);
    }
}

static void pyr_body_face(struct tb *b, const struct layout *L)
{
    const char *ct = L->count_type ? L->count_type : "uchar";
    const char *it = L->index_type ? L->index_type : "int";
    for (int f = 0; f < 5; f++) {
        int n = PYR_F[f][3] < 0 ? 3 : 4;
        if (L->extra_face)
            tb_value(b, L->fmt, "uchar", 10);
        tb_value(b, L->fmt, ct, n);
        for (int k = 0; k < n; k++)
            tb_value(b, L->fmt, it, PYR_F[f][k]);
        if (L->extra_face) {
            tb_value(b, L->fmt, "int", f);
            for (int k = 0; k < f; k++)
                tb_value(b, L->fmt, "float", k);
        }
        tb_eol(b, L->fmt);
    }
}

static void write_pyramid(struct tb *b, const struct layout *L)
{
    const char *eol = L->eol ? L->eol : "\n";
    tb_printf(b, "ply%sformat %s 1.0%scomment made by test_ply%sobj_info pyramid%s", eol,
              FORMAT_NAME[L->fmt], eol, eol, eol);
    if (L->extra_elements)
        tb_printf(b,
                  "element material 2%sproperty uchar red%sproperty float shininess%s"
                  "property list uchar uchar name%s"
                  "element edge 3%sproperty int vertex1%sproperty int vertex2%s"
                  "property list ushort short weights%s",
                  eol, eol, eol, eol, eol, eol, eol, eol);
    if (L->face_first) {
        pyr_header_face(b, L, eol);
        pyr_header_vertex(b, L, eol);
    } else {
        pyr_header_vertex(b, L, eol);
        pyr_header_face(b, L, eol);
    }
    if (L->extra_elements)
        tb_printf(b, "element camera 1%sproperty double view_px%sproperty list uint int tags%s",
                  eol, eol, eol);
    tb_printf(b, "end_header%s", eol);

    if (L->extra_elements) {
        for (int i = 0; i < 2; i++) {
            tb_value(b, L->fmt, "uchar", 10);
            tb_value(b, L->fmt, "float", 0.5);
            tb_value(b, L->fmt, "uchar", 3);
            for (int k = 0; k < 3; k++)
                tb_value(b, L->fmt, "uchar", 'a' + k);
            tb_eol(b, L->fmt);
        }
        for (int i = 0; i < 3; i++) {
            tb_value(b, L->fmt, "int", i);
            tb_value(b, L->fmt, "int", i + 1);
            tb_value(b, L->fmt, "ushort", 2);
            tb_value(b, L->fmt, "short", -1);
            tb_value(b, L->fmt, "short", -2);
            tb_eol(b, L->fmt);
        }
    }
    if (L->face_first) {
        pyr_body_face(b, L);
        pyr_body_vertex(b, L);
    } else {
        pyr_body_vertex(b, L);
        pyr_body_face(b, L);
    }
    if (L->extra_elements) {
        tb_value(b, L->fmt, "double", 1.5);
        tb_value(b, L->fmt, "uint", 2);
        tb_value(b, L->fmt, "int", 10);
        tb_value(b, L->fmt, "int", 13);
        tb_eol(b, L->fmt);
    }
}

/* Parses a private copy of exactly n bytes (so ASan sees any read past the end). On
 * failure also checks that the output was left empty. */
static int parse_bytes(const void *p, size_t n, struct ply_mesh *m, struct diag *d)
{
    diag_clear(d);
    unsigned char *copy = malloc(n ? n : 1);
    if (!copy)
        abort();
    if (n)
        memcpy(copy, p, n);
    int rc = ply_parse(n ? copy : NULL, n, "mesh.ply", m, d);
    free(copy);
    if (rc != 0) {
        CHECK(m->pos == NULL && m->tris == NULL && m->nverts == 0 && m->ntris == 0);
        CHECK_INT(d->code, rc);
        CHECK(d->msg[0] != '\0');
        CHECK(strchr(d->msg, '\n') == NULL);
    } else {
        CHECK_INT(d->code, DIAG_OK);
    }
    return rc;
}

static int parse_str(const char *s, struct ply_mesh *m, struct diag *d)
{
    return parse_bytes(s, strlen(s), m, d);
}

static int parse_tb(const struct tb *b, struct ply_mesh *m, struct diag *d)
{
    return parse_bytes(b->p, b->n, m, d);
}

/* 1 if m is exactly the pyramid. */
static int is_pyramid(const struct ply_mesh *m)
{
    if (m->nverts != 5 || m->ntris != 6 || !m->pos || !m->tris)
        return 0;
    for (int i = 0; i < 5; i++)
        for (int k = 0; k < 3; k++)
            if (m->pos[3 * i + k] != (float)PYR_V[i][k])
                return 0;
    for (int t = 0; t < 6; t++)
        for (int k = 0; k < 3; k++)
            if (m->tris[3 * t + k] != PYR_T[t][k])
                return 0;
    return 1;
}

static int parse_layout(const struct layout *L, struct ply_mesh *m, struct diag *d)
{
    struct tb b = {0};
    write_pyramid(&b, L);
    int rc = parse_tb(&b, m, d);
    tb_free(&b);
    return rc;
}

/* Expects success and the pyramid; prints the diagnostic otherwise. */
static void check_pyramid_layout(const struct layout *L, const char *what)
{
    struct ply_mesh m;
    struct diag d;
    int rc = parse_layout(L, &m, &d);
    if (rc != 0 || !is_pyramid(&m)) {
        fprintf(stderr, "  %s (format %s): rc %d: %s:%d: %s\n", what, FORMAT_NAME[L->fmt], rc,
                d.file, d.line, d.msg);
        test_failures_in_this_test++;
    }
    ply_mesh_release(&m);
}

/* Expects failure with `code`, a message containing `needle` and (if line >= 0) d.line. */
static void expect_error(int rc, const struct diag *d, int code, int line, const char *needle)
{
    CHECK_INT(rc, code);
    CHECK_INT(d->code, code);
    CHECK_CONTAINS(d->msg, needle);
    if (line >= 0)
        CHECK_INT(d->line, line);
    CHECK(!strcmp(d->file, "mesh.ply"));
}

static void expect_str_error(const char *text, int code, int line, const char *needle)
{
    struct ply_mesh m;
    struct diag d;
    int rc = parse_str(text, &m, &d);
    if (rc != code || !strstr(d.msg, needle) || (line >= 0 && d.line != line))
        fprintf(stderr, "  for input:\n%s\n  got rc %d line %d: %s\n", text, rc, d.line, d.msg);
    expect_error(rc, &d, code, line, needle);
    ply_mesh_release(&m);
}

/* ---------------------------------------------------------------- well-formed input */

TEST(ascii_triangles_exact)
{
    const char *text = "ply\n"
                       "format ascii 1.0\n"
                       "comment a tetrahedron\n"
                       "element vertex 4\n"
                       "property float x\n"
                       "property float y\n"
                       "property float z\n"
                       "element face 4\n"
                       "property list uchar int vertex_indices\n"
                       "end_header\n"
                       "0 0 0\n"
                       "1.5 0 0\n"
                       "0 -2.25 0\n"
                       "0 0 1e-3\n"
                       "3 0 1 2\n"
                       "3 0 1 3\n"
                       "3 1 2 3\n"
                       "3 2 0 3\n";
    struct ply_mesh m;
    struct diag d;
    REQUIRE(parse_str(text, &m, &d) == 0);
    CHECK_INT(m.nverts, 4);
    CHECK_INT(m.ntris, 4);
    static const float want_pos[12] = {0, 0, 0, 1.5f, 0, 0, 0, -2.25f, 0, 0, 0, 1e-3f};
    static const uint32_t want_tris[12] = {0, 1, 2, 0, 1, 3, 1, 2, 3, 2, 0, 3};
    for (int i = 0; i < 12; i++) {
        CHECK(m.pos[i] == want_pos[i]);
        CHECK_INT(m.tris[i], want_tris[i]);
    }
    ply_mesh_release(&m);
}

TEST(ascii_cube_quads_vertex_index_fan_order)
{
    /* the staged hw2 cube.ply layout: 6 quads, "vertex_index" */
    const char *text = "ply\n"
                       "format ascii 1.0\n"
                       "element vertex 8\n"
                       "property float x\n"
                       "property float y\n"
                       "property float z\n"
                       "element face 6\n"
                       "property list uchar int vertex_index\n"
                       "end_header\n"
                       "-1 -1 -1\n1 -1 -1\n1 1 -1\n-1 1 -1\n"
                       "-1 -1 1\n1 -1 1\n1 1 1\n-1 1 1\n"
                       "4 0 3 2 1\n"
                       "4 4 5 6 7\n"
                       "4 0 1 5 4\n"
                       "4 1 2 6 5\n"
                       "4 2 3 7 6\n"
                       "4 3 0 4 7\n";
    struct ply_mesh m;
    struct diag d;
    REQUIRE(parse_str(text, &m, &d) == 0);
    CHECK_INT(m.nverts, 8);
    REQUIRE(m.ntris == 12);
    static const uint32_t want[36] = {0, 3, 2, 0, 2, 1, 4, 5, 6, 4, 6, 7, 0, 1, 5, 0, 5, 4,
                                      1, 2, 6, 1, 6, 5, 2, 3, 7, 2, 7, 6, 3, 0, 4, 3, 4, 7};
    for (int i = 0; i < 36; i++)
        CHECK_INT(m.tris[i], want[i]);
    CHECK(m.pos[3 * 6 + 0] == 1.0f && m.pos[3 * 6 + 1] == 1.0f && m.pos[3 * 6 + 2] == 1.0f);
    CHECK(m.pos[3 * 0 + 0] == -1.0f);
    ply_mesh_release(&m);
}

TEST(ngon_fan_order_and_face_size_limit)
{
    /* a 1024-gon (the limit) is accepted and fanned from its first vertex; 1025 is not */
    for (int n = PLY_MAX_FACE_VERTICES; n <= PLY_MAX_FACE_VERTICES + 1; n++) {
        for (int fmt = F_ASCII; fmt <= F_BE; fmt++) {
            struct tb b = {0};
            tb_printf(&b,
                      "ply\nformat %s 1.0\nelement vertex %d\nproperty float x\n"
                      "property float y\nproperty float z\nelement face 1\n"
                      "property list ushort uint vertex_indices\nend_header\n",
                      FORMAT_NAME[fmt], n);
            for (int i = 0; i < n; i++) {
                tb_value(&b, fmt, "float", i);
                tb_value(&b, fmt, "float", 0);
                tb_value(&b, fmt, "float", 1);
                tb_eol(&b, fmt);
            }
            tb_value(&b, fmt, "ushort", n);
            for (int i = 0; i < n; i++)
                tb_value(&b, fmt, "uint", (i * 7) % n); /* a permutation (7 is coprime to n) */
            struct ply_mesh m;
            struct diag d;
            int rc = parse_tb(&b, &m, &d);
            if (n == PLY_MAX_FACE_VERTICES) {
                CHECK_INT(rc, 0);
                CHECK_INT(m.ntris, n - 2);
                for (uint32_t t = 0; rc == 0 && t < m.ntris; t++) {
                    CHECK_INT(m.tris[3 * t + 0], 0);
                    CHECK_INT(m.tris[3 * t + 1], ((t + 1) * 7) % n);
                    CHECK_INT(m.tris[3 * t + 2], ((t + 2) * 7) % n);
                }
            } else {
                expect_error(rc, &d, DIAG_ELIMIT, fmt == F_ASCII ? -1 : 0, "face 0 has 1025");
            }
            ply_mesh_release(&m);
            tb_free(&b);
        }
    }
}

TEST(binary_every_coordinate_type_both_endians)
{
    for (size_t t = 0; t < NELEM(ALL_TYPES); t++)
        for (int fmt = F_ASCII; fmt <= F_BE; fmt++) {
            struct layout L = {.fmt = fmt, .xyz_type = ALL_TYPES[t]};
            check_pyramid_layout(&L, ALL_TYPES[t]);
        }
}

TEST(binary_every_list_type_both_endians)
{
    for (size_t c = 0; c < NELEM(INT_TYPES); c++)
        for (size_t i = 0; i < NELEM(INT_TYPES); i++)
            for (int fmt = F_ASCII; fmt <= F_BE; fmt++) {
                struct layout L = {
                    .fmt = fmt, .count_type = INT_TYPES[c], .index_type = INT_TYPES[i]};
                char what[64];
                snprintf(what, sizeof what, "list %s %s", INT_TYPES[c], INT_TYPES[i]);
                check_pyramid_layout(&L, what);
                L.list_name = "vertex_index";
                check_pyramid_layout(&L, what);
            }
}

TEST(extra_vertex_properties_are_skipped)
{
    for (int fmt = F_ASCII; fmt <= F_BE; fmt++) {
        struct layout L = {.fmt = fmt, .extra_vertex = 1};
        check_pyramid_layout(&L, "extra vertex properties");
        L.xyz_type = "double";
        check_pyramid_layout(&L, "extra vertex properties, double xyz");
        L.xyz_type = "ushort";
        check_pyramid_layout(&L, "extra vertex properties, ushort xyz");
    }
}

TEST(extra_elements_and_face_properties_are_skipped)
{
    for (int fmt = F_ASCII; fmt <= F_BE; fmt++) {
        struct layout L = {.fmt = fmt, .extra_elements = 1};
        check_pyramid_layout(&L, "extra elements");
        L.extra_face = 1;
        check_pyramid_layout(&L, "extra elements and face properties");
        L.extra_vertex = 1;
        L.index_type = "uint16";
        check_pyramid_layout(&L, "everything extra");
    }
}

TEST(face_element_before_vertex_element)
{
    for (int fmt = F_ASCII; fmt <= F_BE; fmt++) {
        struct layout L = {.fmt = fmt, .face_first = 1};
        check_pyramid_layout(&L, "face first");
        L.extra_elements = L.extra_vertex = L.extra_face = 1;
        check_pyramid_layout(&L, "face first, everything extra");
    }
    /* an index beyond the vertex count is still caught when the faces come first */
    const char *text = "ply\nformat ascii 1.0\nelement face 1\n"
                       "property list uchar int vertex_indices\nelement vertex 3\n"
                       "property float x\nproperty float y\nproperty float z\nend_header\n"
                       "3 0 1 3\n0 0 0\n1 0 0\n0 1 0\n";
    expect_str_error(text, DIAG_EINPUT, 10, "face 0 index 3 is out of range (3 vertices)");
}

TEST(crlf_header_ascii_and_binary)
{
    for (int fmt = F_ASCII; fmt <= F_BE; fmt++) {
        struct layout L = {.fmt = fmt, .eol = "\r\n"};
        check_pyramid_layout(&L, "crlf header");
        L.extra_elements = 1;
        check_pyramid_layout(&L, "crlf header, extra elements");
    }
    /* ascii body with CRLF line ends too, and the line numbers still count */
    const char *text = "ply\r\nformat ascii 1.0\r\nelement vertex 3\r\nproperty float x\r\n"
                       "property float y\r\nproperty float z\r\nelement face 1\r\n"
                       "property list uchar int vertex_indices\r\nend_header\r\n"
                       "0 0 0\r\n1 0 0\r\n0 1 x\r\n3 0 1 2\r\n";
    expect_str_error(text, DIAG_EINPUT, 12, "malformed number 'x' in vertex 2");
}

/* A binary LE/BE file of one triangle whose first body byte is `first`. */
static void write_first_byte_file(struct tb *b, int fmt, const char *eol, unsigned char first)
{
    tb_printf(b,
              "ply%sformat %s 1.0%selement vertex 3%sproperty float x%sproperty float y%s"
              "property float z%selement face 1%sproperty list uchar int vertex_indices%s"
              "end_header%s",
              eol, FORMAT_NAME[fmt], eol, eol, eol, eol, eol, eol, eol, eol);
    /* vertex 0 x: a float whose first byte in file order is `first` */
    uint32_t bits = fmt == F_LE ? 0x3f800000u | first : ((uint32_t)first << 24) | 0x00abcdefu;
    tb_u32(b, fmt, bits);
    for (int i = 1; i < 9; i++)
        tb_value(b, fmt, "float", i);
    tb_value(b, fmt, "uchar", 3);
    for (int i = 0; i < 3; i++)
        tb_value(b, fmt, "int", i);
}

TEST(binary_body_starting_with_lf_or_cr)
{
    static const unsigned char firsts[] = {0x0a, 0x0d};
    static const char *const eols[] = {"\n", "\r\n"};
    for (int fmt = F_LE; fmt <= F_BE; fmt++)
        for (int e = 0; e < 2; e++)
            for (int f = 0; f < 2; f++) {
                struct tb b = {0};
                write_first_byte_file(&b, fmt, eols[e], firsts[f]);
                /* the byte right after end_header's terminator is the data */
                size_t hdr = (size_t)((unsigned char *)memmem(b.p, b.n, "end_header", 10) - b.p) +
                             10 + strlen(eols[e]);
                CHECK_INT(b.p[hdr], firsts[f]);
                struct ply_mesh m;
                struct diag d;
                int rc = parse_tb(&b, &m, &d);
                CHECK_INT(rc, 0);
                if (rc == 0) {
                    uint32_t bits;
                    memcpy(&bits, &m.pos[0], 4);
                    uint32_t want = fmt == F_LE ? 0x3f800000u | firsts[f]
                                                : ((uint32_t)firsts[f] << 24) | 0xabcdefu;
                    CHECK_INT(bits, want);
                    CHECK(m.pos[8] == 8.0f);
                    CHECK_INT(m.ntris, 1);
                    CHECK_INT(m.tris[2], 2);
                } else {
                    fprintf(stderr, "  %s\n", d.msg);
                }
                ply_mesh_release(&m);
                tb_free(&b);
            }
}

TEST(trailing_bytes_binary_ignored_ascii_only_whitespace)
{
    struct tb b = {0};
    struct layout L = {.fmt = F_LE};
    write_pyramid(&b, &L);
    tb_put(&b, "\x01\x02garbage", 9);
    struct ply_mesh m;
    struct diag d;
    CHECK_INT(parse_tb(&b, &m, &d), 0);
    CHECK(is_pyramid(&m));
    ply_mesh_release(&m);
    tb_free(&b);

    L.fmt = F_ASCII;
    write_pyramid(&b, &L);
    tb_put(&b, "\n \t\r\n\n", 6);
    CHECK_INT(parse_tb(&b, &m, &d), 0);
    CHECK(is_pyramid(&m));
    ply_mesh_release(&m);
    tb_put(&b, "7\n", 2);
    int rc = parse_tb(&b, &m, &d);
    expect_error(rc, &d, DIAG_EINPUT, 25, "unexpected data after the last element: '7'");
    tb_free(&b);
}

TEST(element_without_properties_is_skipped_whatever_its_count)
{
    for (int fmt = F_ASCII; fmt <= F_BE; fmt++) {
        struct tb b = {0};
        tb_printf(&b,
                  "ply\nformat %s 1.0\nelement nothing 18446744073709551615\n"
                  "element vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
                  "element face 1\nproperty list uchar int vertex_indices\nend_header\n",
                  FORMAT_NAME[fmt]);
        for (int i = 0; i < 9; i++)
            tb_value(&b, fmt, "float", i);
        tb_value(&b, fmt, "uchar", 3);
        for (int i = 0; i < 3; i++)
            tb_value(&b, fmt, "int", 2 - i);
        struct ply_mesh m;
        struct diag d;
        CHECK_INT(parse_tb(&b, &m, &d), 0);
        CHECK_INT(m.ntris, 1);
        CHECK(m.ntris == 1 && m.tris[0] == 2 && m.tris[2] == 0);
        ply_mesh_release(&m);
        tb_free(&b);
    }
}

TEST(empty_mesh_has_null_arrays)
{
    const char *text = "ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\n"
                       "property float y\nproperty float z\nelement face 0\n"
                       "property list uchar int vertex_indices\nend_header\n";
    struct ply_mesh m;
    struct diag d;
    CHECK_INT(parse_str(text, &m, &d), 0);
    CHECK(m.nverts == 0 && m.ntris == 0 && m.pos == NULL && m.tris == NULL);
    ply_mesh_release(&m);
}

TEST(release_is_idempotent)
{
    struct layout L = {.fmt = F_BE};
    struct ply_mesh m;
    struct diag d;
    REQUIRE(parse_layout(&L, &m, &d) == 0);
    ply_mesh_release(&m);
    CHECK(m.pos == NULL && m.tris == NULL && m.nverts == 0 && m.ntris == 0);
    ply_mesh_release(&m);
    ply_mesh_release(NULL);
}

/* A decimal token in one of the shapes PLY writers use, plus shapes that take the slow
 * path (many digits, big exponents, subnormals). */
static void random_number(uint32_t *seed, char *out, size_t n)
{
#define NEXT() (*seed = *seed * 1664525u + 1013904223u, *seed >> 8)
    unsigned kind = NEXT() % 7;
    const char *sign = NEXT() % 3 == 0 ? "-" : NEXT() % 5 == 0 ? "+" : "";
    unsigned a = NEXT() % 100000, b = NEXT() % 10000000;
    switch (kind) {
    case 0:
        snprintf(out, n, "%s%u.%06u", sign, a % 1000, b % 1000000);
        break;
    case 1:
        snprintf(out, n, "%s%u", sign, a);
        break;
    case 2:
        snprintf(out, n, "%s0.%07u", sign, b);
        break;
    case 3:
        snprintf(out, n, "%s%u.%07ue%d", sign, a % 10, b, (int)(NEXT() % 70) - 40);
        break;
    case 4:
        snprintf(out, n, "%s%u%07u.%u%07u", sign, a, b, a, b); /* > 19 digits at times */
        break;
    case 5:
        snprintf(out, n, "%s%.9g", sign, (double)a * 1e-3 / (double)(b + 1));
        break;
    default:
        snprintf(out, n, "%s%u.%ue-%u", sign, a % 10, b, 30 + (unsigned)(NEXT() % 15));
        break;
    }
#undef NEXT
}

TEST(ascii_numbers_match_strtof)
{
    enum { N = 4000 };
    static char tok[N][3][64];
    uint32_t seed = 12345;
    struct tb b = {0};
    tb_printf(&b,
              "ply\nformat ascii 1.0\nelement vertex %d\nproperty float x\n"
              "property double y\nproperty float32 z\nelement face 0\n"
              "property list uchar int vertex_indices\nend_header\n",
              N);
    for (int i = 0; i < N; i++) {
        for (int k = 0; k < 3; k++) {
            random_number(&seed, tok[i][k], sizeof tok[i][k]);
            tb_printf(&b, "%s%s", tok[i][k], k == 2 ? "\n" : " ");
        }
    }
    struct ply_mesh m;
    struct diag d;
    int rc = parse_tb(&b, &m, &d);
    if (rc)
        fprintf(stderr, "  line %d: %s\n", d.line, d.msg);
    REQUIRE(rc == 0);
    int bad = 0;
    for (int i = 0; i < N; i++)
        for (int k = 0; k < 3; k++) {
            float want = k == 1 ? (float)strtod(tok[i][k], NULL) : strtof(tok[i][k], NULL);
            if (memcmp(&want, &m.pos[3 * i + k], 4) != 0 && bad++ < 5)
                fprintf(stderr, "  '%s': got %.9g want %.9g\n", tok[i][k], m.pos[3 * i + k], want);
        }
    CHECK_INT(bad, 0);
    ply_mesh_release(&m);
    tb_free(&b);
}

/* ---------------------------------------------------------------- hostile input */

static const char ASCII_HEAD[] = "ply\n"                                    /* 1 */
                                 "format ascii 1.0\n"                       /* 2 */
                                 "element vertex 3\n"                       /* 3 */
                                 "property float x\n"                       /* 4 */
                                 "property float y\n"                       /* 5 */
                                 "property float z\n"                       /* 6 */
                                 "element face 1\n"                         /* 7 */
                                 "property list uchar int vertex_indices\n" /* 8 */
                                 "end_header\n";                            /* 9 */

static void expect_ascii_body_error(const char *body, int code, int line, const char *needle)
{
    char text[4096];
    snprintf(text, sizeof text, "%s%s", ASCII_HEAD, body);
    expect_str_error(text, code, line, needle);
}

TEST(empty_buffer_rejected)
{
    struct ply_mesh m;
    struct diag d;
    int rc = parse_bytes("", 0, &m, &d);
    expect_error(rc, &d, DIAG_EINPUT, -1, "empty");
    expect_str_error("p", DIAG_EINPUT, 1, "not a PLY file");
    expect_str_error("ply", DIAG_EINPUT, 1, "no end_header");
    expect_str_error("ply\n", DIAG_EINPUT, 2, "no end_header");
}

TEST(header_errors_name_the_problem_and_line)
{
    expect_str_error("plz\nformat ascii 1.0\n", DIAG_EINPUT, 1, "not a PLY file");
    expect_str_error("ply2\nformat ascii 1.0\nend_header\n", DIAG_EINPUT, 1, "not a PLY file");
    expect_str_error("\x7f"
                     "ELF\x02\x01",
                     DIAG_EINPUT, 1, "not a PLY file");
    expect_str_error("ply\nformat binary_middle_endian 1.0\nend_header\n", DIAG_EINPUT, 2,
                     "unknown format 'binary_middle_endian'");
    expect_str_error("ply\nformat ascii 2.0\nend_header\n", DIAG_EINPUT, 2,
                     "unsupported PLY version '2.0'");
    expect_str_error("ply\nformat ascii\nend_header\n", DIAG_EINPUT, 2, "malformed format line");
    expect_str_error("ply\nformat ascii 1.0\nformat ascii 1.0\nend_header\n", DIAG_EINPUT, 3,
                     "second format line");
    expect_str_error("ply\nelement vertex 0\nproperty float x\nproperty float y\n"
                     "property float z\nelement face 0\nproperty list uchar int vertex_indices\n"
                     "end_header\n",
                     DIAG_EINPUT, 8, "no format line");
    expect_str_error("ply\nformat ascii 1.0\nelement vertex 3\nproperty float128 x\n", DIAG_EINPUT,
                     4, "unknown property type 'float128'");
    expect_str_error("ply\nformat ascii 1.0\nelement face 3\nproperty list uchar quad v\n",
                     DIAG_EINPUT, 4, "unknown property type 'quad'");
    expect_str_error("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
                     "property float y\nelement face 0\nproperty list uchar int vertex_indices\n"
                     "end_header\n",
                     DIAG_EINPUT, 3, "vertex element has no 'z' property");
    expect_str_error("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
                     "property float y\nproperty float z\nelement face 1\n"
                     "property list uchar int corners\nend_header\n",
                     DIAG_EINPUT, 7, "face element has no vertex_indices list");
    expect_str_error("ply\nformat ascii 1.0\nelement face 1\n"
                     "property list uchar int vertex_indices\nend_header\n",
                     DIAG_EINPUT, 5, "no vertex element");
    expect_str_error("ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\n"
                     "property float y\nproperty float z\nend_header\n",
                     DIAG_EINPUT, 7, "no face element");
    expect_str_error("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n", DIAG_EINPUT, 5,
                     "no end_header");
    expect_str_error("ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\n"
                     "property float y\nproperty float z\nelement face 0\n"
                     "property list uchar int vertex_indices\nend_header",
                     DIAG_EINPUT, 9, "end_header is not followed by a newline");
    expect_str_error("ply\nformat ascii 1.0\nproperty float x\n", DIAG_EINPUT, 3,
                     "property line before any element");
    expect_str_error("ply\nformat ascii 1.0\nelephant 3\n", DIAG_EINPUT, 3,
                     "unknown header keyword 'elephant'");
    expect_str_error("ply\nformat ascii 1.0\nelement vertex -5\n", DIAG_EINPUT, 3,
                     "malformed count '-5'");
    expect_str_error("ply\nformat ascii 1.0\nelement vertex\n", DIAG_EINPUT, 3,
                     "malformed element line");
    expect_str_error("ply\nformat ascii 1.0\nelement vertex 1\nproperty float\n", DIAG_EINPUT, 4,
                     "malformed property line");
    expect_str_error("ply\nformat ascii 1.0\nelement vertex 1\nproperty list uchar x\n",
                     DIAG_EINPUT, 4, "malformed property line");
    expect_str_error("ply\nformat ascii 1.0\nelement vertex 1\nproperty list float int x\n",
                     DIAG_EINPUT, 4, "a list count must be an integer type");
    expect_str_error("ply\nformat ascii 1.0\nelement face 1\n"
                     "property list uchar float vertex_indices\n",
                     DIAG_EINPUT, 4, "indices must be an integer type");
    expect_str_error("ply\nformat ascii 1.0\nelement face 1\nproperty int vertex_index\n",
                     DIAG_EINPUT, 4, "face property 'vertex_index' must be a list");
    expect_str_error("ply\nformat ascii 1.0\nelement face 1\n"
                     "property list uchar int vertex_index\n"
                     "property list uchar int vertex_indices\n",
                     DIAG_EINPUT, 5, "face element has two vertex index lists");
    expect_str_error("ply\nformat ascii 1.0\nelement vertex 1\nproperty list uchar float x\n",
                     DIAG_EINPUT, 4, "vertex property 'x' is a list");
    expect_str_error("ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n"
                     "property double x\n",
                     DIAG_EINPUT, 5, "vertex element has two 'x' properties");
    expect_str_error("ply\nformat ascii 1.0\nelement vertex 1\nelement vertex 1\n", DIAG_EINPUT, 4,
                     "second vertex element");
    expect_str_error("ply\nformat ascii 1.0\nelement vertex 1\nend_header now\n", DIAG_EINPUT, 4,
                     "unexpected words after end_header");
    expect_str_error("ply\nformat ascii 1.0\ncomment a b c d e f g h i j\n"
                     "obj_info 1 2 3 4 5 6 7 8 9\nelement a 1 2 3 4 5 6 7 8\n",
                     DIAG_EINPUT, 5, "more than 8 words");
}

TEST(header_size_limit)
{
    /* a header just under the limit (all comments) parses */
    struct tb b = {0};
    tb_printf(&b, "ply\nformat ascii 1.0\n");
    while (b.n < PLY_MAX_HEADER_BYTES - 4096)
        tb_printf(&b, "comment %0100d\n", 0);
    tb_printf(&b, "%s", strstr(ASCII_HEAD, "element vertex"));
    tb_printf(&b, "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
    struct ply_mesh m;
    struct diag d;
    CHECK_INT(parse_tb(&b, &m, &d), 0);
    CHECK_INT(m.ntris, 1);
    ply_mesh_release(&m);
    tb_free(&b);

    /* a longer one is refused as a limit, not read to its end */
    tb_printf(&b, "ply\nformat ascii 1.0\n");
    while (b.n < PLY_MAX_HEADER_BYTES + 4096)
        tb_printf(&b, "comment %0100d\n", 0);
    tb_printf(&b, "%s", strstr(ASCII_HEAD, "element vertex"));
    int rc = parse_tb(&b, &m, &d);
    expect_error(rc, &d, DIAG_ELIMIT, -1, "header is longer than");
    tb_free(&b);

    /* one endless first line */
    tb_printf(&b, "ply");
    while (b.n < PLY_MAX_HEADER_BYTES + 10)
        tb_printf(&b, "%01000d", 0);
    rc = parse_tb(&b, &m, &d);
    CHECK(rc != 0);
    tb_free(&b);
}

TEST(malformed_ascii_numbers_report_line)
{
    expect_ascii_body_error("0 0 0\n1.0.0 0 0\n0 1 0\n3 0 1 2\n", DIAG_EINPUT, 11,
                            "malformed number '1.0.0' in vertex 1");
    expect_ascii_body_error("0 0 0\n1 0 0\n0 abc 0\n3 0 1 2\n", DIAG_EINPUT, 12,
                            "malformed number 'abc' in vertex 2");
    expect_ascii_body_error("0 0 0\n1 0 0\n0 1 0\n\n\n3 0 1 2x\n", DIAG_EINPUT, 15,
                            "malformed integer '2x' in face 0");
    expect_ascii_body_error("0 0 0\n1 0 0\n0 1 0\n3.0 0 1 2\n", DIAG_EINPUT, 13,
                            "malformed integer '3.0' in face 0");
    expect_ascii_body_error("0 0 0\n1 0 0\n0 1 0\n300 0 1 2\n", DIAG_EINPUT, 13,
                            "value 300 in face 0 does not fit the type 'uchar'");
    expect_ascii_body_error("0 0 0\n1 0 0\n0 1 0\n3 0 1 99999999999999999999\n", DIAG_EINPUT, 13,
                            "malformed integer");
    expect_ascii_body_error("0 0 0 1 0 0\n0 1 0 3\n0 1\n\n3", DIAG_EINPUT, 14,
                            "face 0 index 3 is out of range");
    /* a token too long to be a number */
    char body[600];
    memset(body, '1', 300);
    snprintf(body + 300, sizeof body - 300, " 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
    expect_ascii_body_error(body, DIAG_EINPUT, 10, "malformed number");
}

TEST(truncated_ascii_reports_element_and_line)
{
    expect_ascii_body_error("0 0 0\n1 0 0\n0 1\n", DIAG_EINPUT, -1, "truncated");
    expect_ascii_body_error("0 0 0\n1 0 0\n0 1 0\n3 0 1", DIAG_EINPUT, 13,
                            "truncated: file ends in face 0 of 1");
    expect_ascii_body_error("0 0 0\n1 0 0\n0 1 0\n3 0 1\n\n", DIAG_EINPUT, 15,
                            "truncated: file ends in face 0 of 1");
}

TEST(index_out_of_range_rejected)
{
    expect_ascii_body_error("0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n", DIAG_EINPUT, 13,
                            "face 0 index 3 is out of range (3 vertices)");
    for (int fmt = F_LE; fmt <= F_BE; fmt++) {
        struct tb b = {0};
        tb_printf(&b,
                  "ply\nformat %s 1.0\nelement vertex 50\nproperty float x\n"
                  "property float y\nproperty float z\nelement face 13\n"
                  "property list uchar int vertex_indices\nend_header\n",
                  FORMAT_NAME[fmt]);
        for (int i = 0; i < 150; i++)
            tb_value(&b, fmt, "float", i);
        for (int f = 0; f < 13; f++) {
            tb_value(&b, fmt, "uchar", 3);
            tb_value(&b, fmt, "int", 0);
            tb_value(&b, fmt, "int", f == 12 ? 99 : 1);
            tb_value(&b, fmt, "int", 2);
        }
        struct ply_mesh m;
        struct diag d;
        int rc = parse_tb(&b, &m, &d);
        expect_error(rc, &d, DIAG_EINPUT, 0, "face 12 index 99 is out of range (50 vertices)");
        tb_free(&b);
    }
}

TEST(negative_index_rejected)
{
    expect_ascii_body_error("0 0 0\n1 0 0\n0 1 0\n3 0 -1 2\n", DIAG_EINPUT, 13,
                            "face 0 has a negative vertex index (-1)");
    static const char *const itypes[] = {"char", "short", "int"};
    for (int fmt = F_LE; fmt <= F_BE; fmt++)
        for (int t = 0; t < 3; t++) {
            struct tb b = {0};
            tb_printf(&b,
                      "ply\nformat %s 1.0\nelement vertex 3\nproperty float x\n"
                      "property float y\nproperty float z\nelement face 2\n"
                      "property list uchar %s vertex_indices\nend_header\n",
                      FORMAT_NAME[fmt], itypes[t]);
            for (int i = 0; i < 9; i++)
                tb_value(&b, fmt, "float", i);
            for (int f = 0; f < 2; f++) {
                tb_value(&b, fmt, "uchar", 3);
                tb_value(&b, fmt, itypes[t], 0);
                tb_value(&b, fmt, itypes[t], 1);
                tb_value(&b, fmt, itypes[t], f == 1 ? -2 : 2);
            }
            struct ply_mesh m;
            struct diag d;
            int rc = parse_tb(&b, &m, &d);
            expect_error(rc, &d, DIAG_EINPUT, 0, "face 1 has a negative vertex index (-2)");
            tb_free(&b);
        }
}

TEST(face_with_two_vertices_rejected)
{
    expect_ascii_body_error("0 0 0\n1 0 0\n0 1 0\n2 0 1\n", DIAG_EINPUT, 13,
                            "face 0 has 2 vertices (a face needs at least 3)");
    for (int fmt = F_LE; fmt <= F_BE; fmt++) {
        struct tb b = {0};
        tb_printf(&b,
                  "ply\nformat %s 1.0\nelement vertex 3\nproperty float x\n"
                  "property float y\nproperty float z\nelement face 3\n"
                  "property list char uint vertex_indices\nend_header\n",
                  FORMAT_NAME[fmt]);
        for (int i = 0; i < 9; i++)
            tb_value(&b, fmt, "float", i);
        tb_value(&b, fmt, "char", 3);
        for (int i = 0; i < 3; i++)
            tb_value(&b, fmt, "uint", i);
        tb_value(&b, fmt, "char", 2);
        for (int i = 0; i < 2; i++)
            tb_value(&b, fmt, "uint", i);
        tb_value(&b, fmt, "char", 3);
        for (int i = 0; i < 3; i++)
            tb_value(&b, fmt, "uint", i);
        struct ply_mesh m;
        struct diag d;
        int rc = parse_tb(&b, &m, &d);
        expect_error(rc, &d, DIAG_EINPUT, 0, "face 1 has 2 vertices");
        tb_free(&b);
    }
    /* a negative count in a signed count type */
    expect_str_error("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
                     "property float y\nproperty float z\nelement face 1\n"
                     "property list char int vertex_indices\nend_header\n"
                     "0 0 0\n1 0 0\n0 1 0\n-3 0 1 2\n",
                     DIAG_EINPUT, 13, "face 0 has -3 vertices");
}

TEST(face_with_2000_vertices_rejected)
{
    for (int fmt = F_ASCII; fmt <= F_BE; fmt++) {
        struct tb b = {0};
        tb_printf(&b,
                  "ply\nformat %s 1.0\nelement vertex 3\nproperty float x\n"
                  "property float y\nproperty float z\nelement face 1\n"
                  "property list ushort int vertex_indices\nend_header\n",
                  FORMAT_NAME[fmt]);
        for (int i = 0; i < 9; i++)
            tb_value(&b, fmt, "float", i);
        tb_eol(&b, fmt);
        tb_value(&b, fmt, "ushort", 2000);
        for (int i = 0; i < 2000; i++)
            tb_value(&b, fmt, "int", i % 3);
        struct ply_mesh m;
        struct diag d;
        int rc = parse_tb(&b, &m, &d);
        expect_error(rc, &d, DIAG_ELIMIT, fmt == F_ASCII ? 11 : 0,
                     "face 0 has 2000 vertices, more than the limit of 1024");
        tb_free(&b);
    }
    /* a count of 2^32-1 in a uint count: a limit, not an allocation or a long read */
    struct tb b = {0};
    tb_printf(&b, "ply\nformat binary_big_endian 1.0\nelement vertex 3\nproperty float x\n"
                  "property float y\nproperty float z\nelement face 1\n"
                  "property list uint int vertex_indices\nend_header\n");
    for (int i = 0; i < 9; i++)
        tb_value(&b, F_BE, "float", i);
    tb_value(&b, F_BE, "uint", 4294967295.0);
    for (int i = 0; i < 3; i++)
        tb_value(&b, F_BE, "int", i);
    struct ply_mesh m;
    struct diag d;
    int rc = parse_tb(&b, &m, &d);
    expect_error(rc, &d, DIAG_ELIMIT, 0, "face 0 has 4294967295 vertices");
    tb_free(&b);
}

/* Keeps this test process below 1 GiB of address space, so a count that slipped past
 * the checks into an allocation makes the test fail (not under ASan/MSan/TSan, whose
 * shadow memory needs far more address space). */
static void limit_address_space(void)
{
#if !TEST_UNDER_SHADOW_SANITIZER
    struct rlimit rl = {(rlim_t)1 << 30, (rlim_t)1 << 30};
    CHECK(setrlimit(RLIMIT_AS, &rl) == 0);
#endif
}

TEST(huge_counts_rejected_without_big_allocation)
{
    limit_address_space();
    static const char *const tail = "property float x\nproperty float y\nproperty float z\n";
    for (int fmt = F_ASCII; fmt <= F_BE; fmt++) {
        char text[1024];
        struct ply_mesh m;
        struct diag d;
        int rc;
        snprintf(text, sizeof text,
                 "ply\nformat %s 1.0\nelement vertex 4000000000\n%selement face 1\n"
                 "property list uchar int vertex_indices\nend_header\n0 0 0\n",
                 FORMAT_NAME[fmt], tail);
        rc = parse_str(text, &m, &d);
        expect_error(rc, &d, DIAG_ELIMIT, 3, "vertex count 4000000000 exceeds the limit");

        snprintf(text, sizeof text,
                 "ply\nformat %s 1.0\nelement vertex 3\n%selement face 2147483648\n"
                 "property list uchar int vertex_indices\nend_header\n0 0 0\n",
                 FORMAT_NAME[fmt], tail);
        rc = parse_str(text, &m, &d);
        expect_error(rc, &d, DIAG_ELIMIT, 7, "face count 2147483648 exceeds the limit");

        /* within the limits, but far more than the bytes present */
        snprintf(text, sizeof text,
                 "ply\nformat %s 1.0\nelement vertex 200000000\n%selement face 1\n"
                 "property list uchar int vertex_indices\nend_header\n0 0 0 1 0 0\n",
                 FORMAT_NAME[fmt], tail);
        rc = parse_str(text, &m, &d);
        expect_error(rc, &d, DIAG_EINPUT, fmt == F_ASCII ? 11 : 0,
                     fmt == F_ASCII ? "truncated: file ends in vertex 2 of 200000000"
                                    : "truncated: file ends in vertex 1 of 200000000");

        snprintf(text, sizeof text,
                 "ply\nformat %s 1.0\nelement vertex 1\n%selement face 200000000\n"
                 "property list uchar int vertex_indices\nend_header\n0 0 0 3 0 0 0\n",
                 FORMAT_NAME[fmt], tail);
        rc = parse_str(text, &m, &d);
        expect_error(rc, &d, DIAG_EINPUT, fmt == F_ASCII ? 11 : 0,
                     fmt == F_ASCII ? "truncated: file ends in face 1 of 200000000"
                                    : "truncated: file ends in face 0 of 200000000");

        snprintf(text, sizeof text,
                 "ply\nformat %s 1.0\nelement edge 18446744073709551615\nproperty int a\n"
                 "element vertex 1\n%selement face 0\n"
                 "property list uchar int vertex_indices\nend_header\n0 0 0 0\n",
                 FORMAT_NAME[fmt], tail);
        rc = parse_str(text, &m, &d);
        expect_error(rc, &d, DIAG_EINPUT, fmt == F_ASCII ? 13 : 0,
                     fmt == F_ASCII ? "truncated: file ends in edge 4 of 18446744073709551615"
                                    : "truncated: file ends in edge 2 of 18446744073709551615");

        snprintf(text, sizeof text,
                 "ply\nformat %s 1.0\nelement vertex 99999999999999999999999\n%s"
                 "element face 0\nproperty list uchar int vertex_indices\nend_header\n",
                 FORMAT_NAME[fmt], tail);
        rc = parse_str(text, &m, &d);
        expect_error(rc, &d, DIAG_ELIMIT, 3,
                     "count '99999999999999999999999' for element 'vertex' is too large");
    }
    /* a list count of 2^32-1 in an element that is skipped */
    for (int fmt = F_LE; fmt <= F_BE; fmt++) {
        struct tb b = {0};
        tb_printf(&b,
                  "ply\nformat %s 1.0\nelement edge 1\nproperty list uint double v\n"
                  "element vertex 1\n%selement face 0\n"
                  "property list uchar int vertex_indices\nend_header\n",
                  FORMAT_NAME[fmt], tail);
        tb_value(&b, fmt, "uint", 4294967295.0);
        for (int i = 0; i < 8; i++)
            tb_value(&b, fmt, "double", i);
        struct ply_mesh m;
        struct diag d;
        int rc = parse_tb(&b, &m, &d);
        expect_error(rc, &d, DIAG_EINPUT, 0, "truncated: file ends in edge 0 of 1");
        tb_free(&b);
    }
}

TEST(nonfinite_coordinates_rejected_ascii)
{
    expect_ascii_body_error("0 0 0\nnan 0 0\n0 1 0\n3 0 1 2\n", DIAG_EINPUT, 11,
                            "vertex 1 has a non-finite coordinate");
    expect_ascii_body_error("0 0 0\n1 0 0\n0 1 -inf\n3 0 1 2\n", DIAG_EINPUT, 12,
                            "vertex 2 has a non-finite coordinate");
    expect_ascii_body_error("0 0 0\n1 0 0\n0 1 Infinity\n3 0 1 2\n", DIAG_EINPUT, 12,
                            "vertex 2 has a non-finite coordinate");
    expect_ascii_body_error("1e39 0 0\n1 0 0\n0 1 0\n3 0 1 2\n", DIAG_EINPUT, 10,
                            "vertex 0 has a non-finite coordinate");
    const char *dbl = "ply\nformat ascii 1.0\nelement vertex 2\nproperty double x\n"
                      "property double y\nproperty double z\nelement face 0\n"
                      "property list uchar int vertex_indices\nend_header\n"
                      "0 0 0\n1e300 0 0\n";
    expect_str_error(dbl, DIAG_EINPUT, 11, "vertex 1 has a coordinate (1e+300) outside the float");
    dbl = "ply\nformat ascii 1.0\nelement vertex 2\nproperty double x\n"
          "property double y\nproperty double z\nelement face 0\n"
          "property list uchar int vertex_indices\nend_header\n"
          "0 0 0\n1 NaN 0\n";
    expect_str_error(dbl, DIAG_EINPUT, 11, "vertex 1 has a non-finite coordinate");
}

TEST(nonfinite_coordinates_rejected_binary)
{
    /* float NaN/inf in the packed (memcpy) layout, the strided layout and the generic one */
    static const uint32_t bad_bits[] = {0x7fc00000u, 0x7f800000u, 0xff800000u, 0x7f800001u};
    for (int fmt = F_LE; fmt <= F_BE; fmt++)
        for (int extra = 0; extra < 2; extra++)
            for (size_t k = 0; k < NELEM(bad_bits); k++) {
                struct tb b = {0};
                tb_printf(&b,
                          "ply\nformat %s 1.0\nelement vertex 4\nproperty float x\n"
                          "property float y\nproperty float z\n%selement face 0\n"
                          "property list uchar int vertex_indices\nend_header\n",
                          FORMAT_NAME[fmt], extra ? "property list uchar uchar tag\n" : "");
                for (int i = 0; i < 4; i++) {
                    for (int a = 0; a < 3; a++) {
                        if (i == 3 && a == 1)
                            tb_u32(&b, fmt, bad_bits[k]);
                        else
                            tb_value(&b, fmt, "float", a);
                    }
                    if (extra)
                        tb_value(&b, fmt, "uchar", 0);
                }
                struct ply_mesh m;
                struct diag d;
                int rc = parse_tb(&b, &m, &d);
                expect_error(rc, &d, DIAG_EINPUT, 0, "vertex 3 has a non-finite coordinate");
                tb_free(&b);
            }
    /* doubles: infinity, and a finite value no float can hold */
    for (int fmt = F_LE; fmt <= F_BE; fmt++)
        for (int k = 0; k < 2; k++) {
            struct tb b = {0};
            tb_printf(&b,
                      "ply\nformat %s 1.0\nelement vertex 2\nproperty double x\n"
                      "property double y\nproperty double z\nelement face 0\n"
                      "property list uchar int vertex_indices\nend_header\n",
                      FORMAT_NAME[fmt]);
            for (int i = 0; i < 6; i++)
                tb_value(&b, fmt, "double", i == 5 ? (k ? 1e300 : INFINITY) : 1.0);
            struct ply_mesh m;
            struct diag d;
            int rc = parse_tb(&b, &m, &d);
            expect_error(rc, &d, DIAG_EINPUT, 0,
                         k ? "vertex 1 has a coordinate (1e+300) outside the float range"
                           : "vertex 1 has a non-finite coordinate");
            tb_free(&b);
        }
}

/* Offset of the first body byte (after "end_header\n"). */
static size_t body_offset(const struct tb *b)
{
    unsigned char *p = memmem(b->p, b->n, "end_header\n", 11);
    return p ? (size_t)(p - b->p) + 11 : 0;
}

TEST(truncated_binary_at_every_prefix_fails)
{
    for (int fmt = F_LE; fmt <= F_BE; fmt++)
        for (int variant = 0; variant < 3; variant++) {
            struct layout L = {.fmt = fmt};
            if (variant == 1)
                L.extra_vertex = L.extra_elements = L.extra_face = 1;
            if (variant == 2)
                L.face_first = 1, L.xyz_type = "double", L.count_type = "int";
            struct tb b = {0};
            write_pyramid(&b, &L);
            size_t body = body_offset(&b);
            REQUIRE(body > 0);
            struct ply_mesh m;
            struct diag d;
            REQUIRE(parse_tb(&b, &m, &d) == 0 && is_pyramid(&m));
            ply_mesh_release(&m);
            for (size_t n = 0; n < b.n; n++) {
                int rc = parse_bytes(b.p, n, &m, &d);
                if (rc == 0) {
                    fprintf(stderr, "  prefix of %zu of %zu bytes accepted\n", n, b.n);
                    test_failures_in_this_test++;
                    ply_mesh_release(&m);
                    continue;
                }
                CHECK_INT(rc, DIAG_EINPUT);
                if (n >= body && !strstr(d.msg, "truncated")) {
                    fprintf(stderr, "  prefix %zu: %s\n", n, d.msg);
                    test_failures_in_this_test++;
                }
            }
            tb_free(&b);
        }
}

TEST(truncated_ascii_prefixes_never_crash)
{
    struct layout L = {.fmt = F_ASCII, .extra_vertex = 1, .extra_elements = 1, .extra_face = 1};
    struct tb b = {0};
    write_pyramid(&b, &L);
    /* start of the last token: any shorter prefix lacks a value and must fail */
    size_t last = b.n;
    while (last > 0 && isspace((unsigned char)b.p[last - 1]))
        last--;
    while (last > 0 && !isspace((unsigned char)b.p[last - 1]))
        last--;
    for (size_t n = 0; n < b.n; n++) {
        struct ply_mesh m;
        struct diag d;
        int rc = parse_bytes(b.p, n, &m, &d);
        if (n < last && rc == 0) {
            fprintf(stderr, "  prefix of %zu of %zu bytes accepted\n", n, b.n);
            test_failures_in_this_test++;
        }
        ply_mesh_release(&m);
    }
    tb_free(&b);
}

/* On success the mesh must satisfy the contract whatever the input was. */
static void check_mesh_invariants(const struct ply_mesh *m)
{
    for (uint32_t i = 0; i < 3 * m->nverts; i++)
        if (!isfinite(m->pos[i])) {
            fprintf(stderr, "  non-finite coordinate accepted\n");
            test_failures_in_this_test++;
            return;
        }
    for (uint32_t i = 0; i < 3 * m->ntris; i++)
        if (m->tris[i] >= m->nverts) {
            fprintf(stderr, "  index %u >= %u accepted\n", m->tris[i], m->nverts);
            test_failures_in_this_test++;
            return;
        }
}

TEST(random_mutations_never_crash_or_break_invariants)
{
    uint32_t seed = 987654321u;
    for (int fmt = F_ASCII; fmt <= F_BE; fmt++)
        for (int variant = 0; variant < 2; variant++) {
            struct layout L = {.fmt = fmt,
                               .extra_vertex = variant,
                               .extra_elements = variant,
                               .extra_face = variant,
                               .face_first = variant};
            struct tb b = {0};
            write_pyramid(&b, &L);
            unsigned char *work = malloc(b.n);
            REQUIRE(work);
            int accepted = 0;
            for (int iter = 0; iter < 6000; iter++) {
                memcpy(work, b.p, b.n);
                int flips = 1 + (int)((seed >> 16) % 4);
                for (int k = 0; k < flips; k++) {
                    seed = seed * 1664525u + 1013904223u;
                    size_t at = (seed >> 8) % b.n;
                    seed = seed * 1664525u + 1013904223u;
                    static const unsigned char picks[] = {0,    1,    2,    3,   0x0a, 0x0d, 0x20,
                                                          0x7f, 0x80, 0xff, '-', '9',  'e',  '.'};
                    work[at] = (seed >> 24) & 1 ? picks[(seed >> 8) % sizeof picks]
                                                : (unsigned char)(seed >> 16);
                }
                seed = seed * 1664525u + 1013904223u;
                size_t n = (seed >> 8) % 8 == 0 ? (seed >> 12) % b.n : b.n;
                struct ply_mesh m;
                struct diag d;
                if (parse_bytes(work, n, &m, &d) == 0) {
                    accepted++;
                    check_mesh_invariants(&m);
                }
                ply_mesh_release(&m);
            }
            CHECK(accepted > 0); /* some mutations hit skipped data */
            free(work);
            tb_free(&b);
        }
}

/* ---------------------------------------------------------------- files */

TEST(load_file_missing_path_is_enoent)
{
    const char *path = "/nonexistent-tessera-dir/meshes/missing.ply";
    struct ply_mesh m;
    struct diag d;
    diag_clear(&d);
    int rc = ply_load_file(path, &m, &d);
    CHECK_INT(rc, DIAG_ENOENT);
    CHECK_INT(d.code, DIAG_ENOENT);
    CHECK_CONTAINS(d.msg, path);
    CHECK(m.pos == NULL && m.tris == NULL && m.nverts == 0 && m.ntris == 0);
}

TEST(load_file_reads_and_names_the_file)
{
    char path[] = "/tmp/test_ply_XXXXXX";
    int fd = mkstemp(path);
    REQUIRE(fd >= 0);
    struct tb b = {0};
    struct layout L = {.fmt = F_BE, .extra_vertex = 1};
    write_pyramid(&b, &L);
    CHECK(write(fd, b.p, b.n) == (ssize_t)b.n);
    struct ply_mesh m;
    struct diag d;
    diag_clear(&d);
    CHECK_INT(ply_load_file(path, &m, &d), 0);
    CHECK(is_pyramid(&m));
    ply_mesh_release(&m);

    /* an error inside the file carries the path as its file name */
    CHECK(ftruncate(fd, (off_t)(b.n - 1)) == 0);
    diag_clear(&d);
    CHECK_INT(ply_load_file(path, &m, &d), DIAG_EINPUT);
    CHECK(!strcmp(d.file, path));
    CHECK_CONTAINS(d.msg, "truncated: file ends in face 4 of 5");
    close(fd);
    unlink(path);
    tb_free(&b);
}

/* Path of a staged mesh, or NULL (after printing the skip) when ../shared is absent. */
static const char *shared_mesh(const char *file, char *buf, size_t n)
{
    const char *shared = getenv("TESSERA_SHARED");
    if (!shared || !*shared)
        shared = "../shared";
    snprintf(buf, n, "%s/meshes/%s", shared, file);
    if (access(buf, R_OK) != 0) {
        printf("skip: %s absent\n", shared);
        return NULL;
    }
    return buf;
}

TEST(bunny_loads)
{
    char path[4096];
    if (!shared_mesh("bunny.ply", path, sizeof path))
        return;
    struct ply_mesh m;
    struct diag d;
    diag_clear(&d);
    int rc = ply_load_file(path, &m, &d);
    if (rc)
        fprintf(stderr, "  %s\n", d.msg);
    REQUIRE(rc == 0);
    CHECK_INT(m.ntris, 69451);
    CHECK_INT(m.nverts, 35947);
    check_mesh_invariants(&m);
    ply_mesh_release(&m);
}

TEST(bunny_same_through_every_path)
{
    /* the bunny re-encoded as big-endian doubles with extra properties, and as ascii
     * with %.9g (which round-trips floats exactly), must give identical meshes */
    char path[4096];
    if (!shared_mesh("bunny.ply", path, sizeof path))
        return;
    struct ply_mesh ref;
    struct diag d;
    diag_clear(&d);
    REQUIRE(ply_load_file(path, &ref, &d) == 0);
    for (int fmt = F_ASCII; fmt <= F_BE; fmt++) {
        struct tb b = {0};
        const char *xyz = fmt == F_BE ? "double" : "float";
        tb_printf(&b,
                  "ply\nformat %s 1.0\nelement vertex %u\nproperty uchar red\n"
                  "property %s x\nproperty %s y\nproperty %s z\nelement face %u\n"
                  "property list int uint vertex_index\nproperty short flags\nend_header\n",
                  FORMAT_NAME[fmt], ref.nverts, xyz, xyz, xyz, ref.ntris);
        for (uint32_t i = 0; i < ref.nverts; i++) {
            tb_value(&b, fmt, "uchar", i % 256);
            for (int a = 0; a < 3; a++) {
                if (fmt == F_ASCII)
                    tb_printf(&b, "%.9g ", ref.pos[3 * i + a]);
                else
                    tb_value(&b, fmt, xyz, ref.pos[3 * i + a]);
            }
            tb_eol(&b, fmt);
        }
        for (uint32_t t = 0; t < ref.ntris; t++) {
            tb_value(&b, fmt, "int", 3);
            for (int a = 0; a < 3; a++)
                tb_value(&b, fmt, "uint", ref.tris[3 * t + a]);
            tb_value(&b, fmt, "short", -1);
            tb_eol(&b, fmt);
        }
        struct ply_mesh m;
        int rc = parse_tb(&b, &m, &d);
        CHECK_INT(rc, 0);
        if (rc == 0) {
            CHECK(m.nverts == ref.nverts && m.ntris == ref.ntris);
            CHECK(memcmp(m.pos, ref.pos, 12 * (size_t)ref.nverts) == 0);
            CHECK(memcmp(m.tris, ref.tris, 12 * (size_t)ref.ntris) == 0);
        }
        ply_mesh_release(&m);
        tb_free(&b);
    }
    ply_mesh_release(&ref);
}

TEST_MAIN(RUN(ascii_triangles_exact); RUN(ascii_cube_quads_vertex_index_fan_order);
          RUN(ngon_fan_order_and_face_size_limit); RUN(binary_every_coordinate_type_both_endians);
          RUN(binary_every_list_type_both_endians); RUN(extra_vertex_properties_are_skipped);
          RUN(extra_elements_and_face_properties_are_skipped);
          RUN(face_element_before_vertex_element); RUN(crlf_header_ascii_and_binary);
          RUN(binary_body_starting_with_lf_or_cr);
          RUN(trailing_bytes_binary_ignored_ascii_only_whitespace);
          RUN(element_without_properties_is_skipped_whatever_its_count);
          RUN(empty_mesh_has_null_arrays); RUN(release_is_idempotent);
          RUN(ascii_numbers_match_strtof); RUN(empty_buffer_rejected);
          RUN(header_errors_name_the_problem_and_line); RUN(header_size_limit);
          RUN(malformed_ascii_numbers_report_line); RUN(truncated_ascii_reports_element_and_line);
          RUN(index_out_of_range_rejected); RUN(negative_index_rejected);
          RUN(face_with_two_vertices_rejected); RUN(face_with_2000_vertices_rejected);
          RUN(huge_counts_rejected_without_big_allocation);
          RUN(nonfinite_coordinates_rejected_ascii); RUN(nonfinite_coordinates_rejected_binary);
          RUN(truncated_binary_at_every_prefix_fails); RUN(truncated_ascii_prefixes_never_crash);
          RUN(random_mutations_never_crash_or_break_invariants);
          RUN(load_file_missing_path_is_enoent); RUN(load_file_reads_and_names_the_file);
          RUN(bunny_loads); RUN(bunny_same_through_every_path))
