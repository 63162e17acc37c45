/* core/ply.c: the PLY mesh reader (see ply.h).
 *
 * Format: Greg Turk's description of the PLY polygon file format, as published by
 * Paul Bourke, http://paulbourke.net/dataformats/ply/ : a text header ("ply",
 * "format", "comment"/"obj_info", "element NAME COUNT", "property TYPE NAME",
 * "property list COUNT_TYPE ITEM_TYPE NAME", "end_header") followed by the element
 * records in header order, either as whitespace-separated ascii numbers or as
 * packed binary scalars of one byte order.
 *
 * How it reads a file:
 *  1. The header becomes a table of elements and properties whose names point into
 *     the caller's buffer. Each vertex property x/y/z and the face list
 *     vertex_indices/vertex_index gets a role; everything else is skipped.
 *  2. The vertex and face counts are checked against the limits of ply.h. The
 *     position and triangle arrays are then sized to min(count, records the bytes
 *     after the header can hold + 1), where a binary record takes at least its
 *     scalar and list-count bytes (a valid face also its three indices) and an ascii
 *     value at least one byte: a count that the bytes cannot back never turns into
 *     a big allocation, and the file is reported as truncated at the record where
 *     its bytes actually run out ("file ends in vertex 1203 of 5000").
 *  3. The body is read element by element in file order. The header declares every
 *     count before any record, so a face index is checked against the declared vertex
 *     count as it is read: a face element before the vertex element needs no second
 *     pass, and a file that ends before all vertices arrive is reported as truncated.
 *
 * Speed: little-endian float x y z vertices are one memcpy on a little-endian host;
 * vertices of any fixed-size layout are a strided loop; faces of "list uchar
 * int|uint" with three indices are a tight loop (either byte order) that falls back to
 * the generic record reader for any other face. Ascii numbers go through a small
 * tokenizer and an exact decimal fast path (Clinger, "How to Read Floating Point
 * Numbers Accurately", PLDI 1990), with strtof/strtod for everything else.
 *
 * Every read is bounds-checked against [buf, buf+len); sizing the arrays by the bytes
 * present only keeps allocations proportional to the input.
 *
 * Ascii numbers that miss the fast path go to strtof/strtod, so they follow the C
 * locale's decimal point: the program must not switch LC_NUMERIC away from "C". */
#include "core/ply.h"

#include <assert.h>
#include <float.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "base/fileio.h"
#include "base/xmalloc.h"

/* Most words a header line may have ("property list uchar int vertex_indices" is 5). */
#define S_MAX_WORDS 8
/* Longest ascii number token accepted (strtod needs a NUL-terminated copy of it). */
#define S_MAX_NUMBER_CHARS 128
/* Longest piece of input text quoted in a diagnostic. */
#define S_QUOTE_MAX 64
/* Floats checked per block by the finiteness scan (a branch-free inner loop). */
#define S_FINITE_BLOCK 1024

#if defined(__BYTE_ORDER__) && defined(__ORDER_LITTLE_ENDIAN__) && \
    __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__
#define S_HOST_LITTLE_ENDIAN 1
#else
#define S_HOST_LITTLE_ENDIAN 0
#endif

/* The decimal fast path relies on float and double arithmetic being done in their own
 * precision (no x87 extended intermediates). */
#if defined(FLT_EVAL_METHOD) && FLT_EVAL_METHOD == 0
#define S_FAST_DECIMAL 1
#else
#define S_FAST_DECIMAL 0
#endif

enum { S_ASCII, S_BINARY_LE, S_BINARY_BE };

enum { S_T_NONE, S_T_I8, S_T_U8, S_T_I16, S_T_U16, S_T_I32, S_T_U32, S_T_F32, S_T_F64 };

static const uint8_t s_type_size[] = {0, 1, 1, 2, 2, 4, 4, 4, 8};
static const char *const s_type_label[] = {"none", "char", "uchar", "short", "ushort",
                                           "int",  "uint", "float", "double"};

static const struct {
    const char *name;
    uint8_t type;
} s_type_names[] = {
    {"char", S_T_I8},   {"int8", S_T_I8},     {"uchar", S_T_U8},   {"uint8", S_T_U8},
    {"short", S_T_I16}, {"int16", S_T_I16},   {"ushort", S_T_U16}, {"uint16", S_T_U16},
    {"int", S_T_I32},   {"int32", S_T_I32},   {"uint", S_T_U32},   {"uint32", S_T_U32},
    {"float", S_T_F32}, {"float32", S_T_F32}, {"double", S_T_F64}, {"float64", S_T_F64},
};

/* What the reader does with a property. */
enum { S_R_SKIP, S_R_X, S_R_Y, S_R_Z, S_R_FACE };

enum { S_K_OTHER, S_K_VERTEX, S_K_FACE };

/* A piece of the input buffer (not NUL-terminated). */
struct s_str {
    const char *s;
    size_t n;
};

struct s_prop {
    struct s_str name;
    uint8_t type;       /* scalar type, or the item type of a list */
    uint8_t count_type; /* S_T_NONE for a scalar property */
    uint8_t role;       /* S_R_* */
};

struct s_elem {
    struct s_str name;
    uint64_t count;
    size_t first_prop, nprops;
    int line; /* header line of the "element" declaration */
    int kind; /* S_K_* */
};

struct s_ply {
    const uint8_t *buf, *end; /* the whole input */
    const uint8_t *p;         /* read position */
    const char *name;         /* for diagnostics only */
    struct diag *d;
    int format; /* S_ASCII, S_BINARY_* */
    int be;     /* binary big endian */
    int line;   /* current line (header, ascii body) */

    struct s_elem *elems;
    size_t nelems, elems_cap;
    struct s_prop *props;
    size_t nprops, props_cap;
    struct s_elem *vertex, *face; /* resolved after the header (elems may move before) */

    uint32_t nverts; /* declared count: every index is checked against it */
    float *pos;
    size_t pos_cap; /* vertices allocated: the count, or fewer if the bytes cannot hold it */
    uint32_t *tris;
    size_t ntris, tris_cap; /* in triangles */
};

#define S_QUOTE(t) (int)((t).n > S_QUOTE_MAX ? S_QUOTE_MAX : (t).n), (t).s

static int s_fail(struct s_ply *P, int code, int line, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));

/* Records the first error in P->d (file = P->name) and returns `code`. */
static int s_fail(struct s_ply *P, int code, int line, const char *fmt, ...)
{
    char msg[DIAG_MSG_MAX];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    return diag_set(P->d, code, P->name, line, "%s", msg);
}

/* Line number for a body error: the current line for ascii, 0 for binary (whose
 * messages name the element index instead). */
static int s_body_line(const struct s_ply *P) { return P->format == S_ASCII ? P->line : 0; }

static int s_eq(struct s_str t, const char *lit)
{
    size_t n = strlen(lit);
    return t.n == n && memcmp(t.s, lit, n) == 0;
}

static int s_is_space(unsigned char c)
{
    return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\v' || c == '\f';
}

/* ---------------------------------------------------------------- header */

/* Splits [p, eol) into words. Returns the count, or -1 if there are more than max. */
static int s_split(const uint8_t *p, const uint8_t *eol, struct s_str *w, int max)
{
    int n = 0;
    while (p < eol) {
        while (p < eol && s_is_space(*p))
            p++;
        if (p == eol)
            break;
        const uint8_t *s = p;
        while (p < eol && !s_is_space(*p))
            p++;
        if (n == max)
            return -1;
        w[n].s = (const char *)s;
        w[n].n = (size_t)(p - s);
        n++;
    }
    return n;
}

static int s_type_of(struct s_str t)
{
    for (size_t i = 0; i < sizeof s_type_names / sizeof s_type_names[0]; i++)
        if (s_eq(t, s_type_names[i].name))
            return s_type_names[i].type;
    return S_T_NONE;
}

static int s_is_int_type(int type) { return type >= S_T_I8 && type <= S_T_U32; }

/* Parses an unsigned decimal count. Returns -1 if `t` is not all digits, 1 if it is
 * beyond UINT64_MAX. */
static int s_parse_count(struct s_str t, uint64_t *out)
{
    uint64_t v = 0;
    int over = 0;
    if (t.n == 0)
        return -1;
    for (size_t i = 0; i < t.n; i++) {
        unsigned c = (unsigned char)t.s[i] - '0';
        if (c > 9)
            return -1;
        if (v > (UINT64_MAX - c) / 10)
            over = 1;
        else
            v = v * 10 + c;
    }
    *out = v;
    return over;
}

static int s_header_element(struct s_ply *P, const struct s_str *w, int nw)
{
    if (nw != 3)
        return s_fail(P, DIAG_EINPUT, P->line,
                      "malformed element line (expected 'element NAME COUNT')");
    uint64_t count;
    int rc = s_parse_count(w[2], &count);
    if (rc < 0)
        return s_fail(P, DIAG_EINPUT, P->line, "malformed count '%.*s' for element '%.*s'",
                      S_QUOTE(w[2]), S_QUOTE(w[1]));
    if (rc > 0)
        return s_fail(P, DIAG_ELIMIT, P->line, "count '%.*s' for element '%.*s' is too large",
                      S_QUOTE(w[2]), S_QUOTE(w[1]));
    int kind = s_eq(w[1], "vertex") ? S_K_VERTEX : s_eq(w[1], "face") ? S_K_FACE : S_K_OTHER;
    for (size_t i = 0; kind != S_K_OTHER && i < P->nelems; i++)
        if (P->elems[i].kind == kind)
            return s_fail(P, DIAG_EINPUT, P->line, "second %s element",
                          kind == S_K_VERTEX ? "vertex" : "face");
    if (P->nelems == P->elems_cap) {
        P->elems_cap = P->elems_cap ? 2 * P->elems_cap : 8;
        P->elems = xreallocarray(P->elems, P->elems_cap, sizeof *P->elems);
    }
    struct s_elem *e = &P->elems[P->nelems++];
    e->name = w[1];
    e->count = count;
    e->first_prop = P->nprops;
    e->nprops = 0;
    e->line = P->line;
    e->kind = kind;
    return 0;
}

static int s_header_property(struct s_ply *P, const struct s_str *w, int nw)
{
    if (P->nelems == 0)
        return s_fail(P, DIAG_EINPUT, P->line, "property line before any element line");
    struct s_elem *e = &P->elems[P->nelems - 1];
    struct s_prop pr = {.count_type = S_T_NONE, .role = S_R_SKIP};
    if (nw == 3 && !s_eq(w[1], "list")) {
        pr.type = (uint8_t)s_type_of(w[1]);
        if (pr.type == S_T_NONE)
            return s_fail(P, DIAG_EINPUT, P->line, "unknown property type '%.*s'", S_QUOTE(w[1]));
        pr.name = w[2];
    } else if (nw == 5 && s_eq(w[1], "list")) {
        pr.count_type = (uint8_t)s_type_of(w[2]);
        pr.type = (uint8_t)s_type_of(w[3]);
        if (pr.count_type == S_T_NONE)
            return s_fail(P, DIAG_EINPUT, P->line, "unknown property type '%.*s'", S_QUOTE(w[2]));
        if (pr.type == S_T_NONE)
            return s_fail(P, DIAG_EINPUT, P->line, "unknown property type '%.*s'", S_QUOTE(w[3]));
        if (!s_is_int_type(pr.count_type))
            return s_fail(P, DIAG_EINPUT, P->line,
                          "list '%.*s' has count type '%.*s'; a list count must be an integer type",
                          S_QUOTE(w[4]), S_QUOTE(w[2]));
        pr.name = w[4];
    } else {
        return s_fail(P, DIAG_EINPUT, P->line,
                      "malformed property line (expected 'property TYPE NAME' or "
                      "'property list COUNT_TYPE ITEM_TYPE NAME')");
    }

    int is_list = pr.count_type != S_T_NONE;
    if (e->kind == S_K_VERTEX) {
        int axis = s_eq(pr.name, "x")   ? S_R_X
                   : s_eq(pr.name, "y") ? S_R_Y
                   : s_eq(pr.name, "z") ? S_R_Z
                                        : S_R_SKIP;
        if (axis != S_R_SKIP) {
            if (is_list)
                return s_fail(P, DIAG_EINPUT, P->line,
                              "vertex property '%.*s' is a list; a coordinate must be a scalar",
                              S_QUOTE(pr.name));
            for (size_t i = e->first_prop; i < P->nprops; i++)
                if (P->props[i].role == axis)
                    return s_fail(P, DIAG_EINPUT, P->line,
                                  "vertex element has two '%.*s' properties", S_QUOTE(pr.name));
            pr.role = (uint8_t)axis;
        }
    } else if (e->kind == S_K_FACE &&
               (s_eq(pr.name, "vertex_indices") || s_eq(pr.name, "vertex_index"))) {
        if (!is_list)
            return s_fail(P, DIAG_EINPUT, P->line, "face property '%.*s' must be a list",
                          S_QUOTE(pr.name));
        if (!s_is_int_type(pr.type))
            return s_fail(P, DIAG_EINPUT, P->line,
                          "face list '%.*s' has index type '%s'; indices must be an integer type",
                          S_QUOTE(pr.name), s_type_label[pr.type]);
        for (size_t i = e->first_prop; i < P->nprops; i++)
            if (P->props[i].role == S_R_FACE)
                return s_fail(P, DIAG_EINPUT, P->line, "face element has two vertex index lists");
        pr.role = S_R_FACE;
    }

    if (P->nprops == P->props_cap) {
        P->props_cap = P->props_cap ? 2 * P->props_cap : 16;
        P->props = xreallocarray(P->props, P->props_cap, sizeof *P->props);
    }
    P->props[P->nprops++] = pr;
    e->nprops++;
    return 0;
}

static int s_header_format(struct s_ply *P, const struct s_str *w, int nw, int *have_format)
{
    if (*have_format)
        return s_fail(P, DIAG_EINPUT, P->line, "second format line");
    if (nw != 3)
        return s_fail(P, DIAG_EINPUT, P->line,
                      "malformed format line (expected 'format TYPE 1.0')");
    if (s_eq(w[1], "ascii"))
        P->format = S_ASCII;
    else if (s_eq(w[1], "binary_little_endian"))
        P->format = S_BINARY_LE;
    else if (s_eq(w[1], "binary_big_endian"))
        P->format = S_BINARY_BE;
    else
        return s_fail(P, DIAG_EINPUT, P->line, "unknown format '%.*s'", S_QUOTE(w[1]));
    if (!s_eq(w[2], "1.0") && !s_eq(w[2], "1"))
        return s_fail(P, DIAG_EINPUT, P->line, "unsupported PLY version '%.*s' (only 1.0 exists)",
                      S_QUOTE(w[2]));
    P->be = P->format == S_BINARY_BE;
    *have_format = 1;
    return 0;
}

/* Checks what the body reader relies on: a vertex element with x y z, a face element
 * with an index list, and counts within the limits. */
static int s_header_check(struct s_ply *P, int end_line)
{
    P->vertex = P->face = NULL;
    for (size_t i = 0; i < P->nelems; i++) {
        if (P->elems[i].kind == S_K_VERTEX)
            P->vertex = &P->elems[i];
        else if (P->elems[i].kind == S_K_FACE)
            P->face = &P->elems[i];
    }
    if (!P->vertex)
        return s_fail(P, DIAG_EINPUT, end_line, "no vertex element");
    const struct s_elem *v = P->vertex, *f = P->face;
    static const char axis_name[] = "xyz";
    for (int axis = S_R_X; axis <= S_R_Z; axis++) {
        int found = 0;
        for (size_t i = 0; i < v->nprops; i++)
            found |= P->props[v->first_prop + i].role == axis;
        if (!found)
            return s_fail(P, DIAG_EINPUT, v->line, "vertex element has no '%c' property",
                          axis_name[axis - S_R_X]);
    }
    if (!f)
        return s_fail(P, DIAG_EINPUT, end_line, "no face element");
    int found = 0;
    for (size_t i = 0; i < f->nprops; i++)
        found |= P->props[f->first_prop + i].role == S_R_FACE;
    if (!found)
        return s_fail(P, DIAG_EINPUT, f->line,
                      "face element has no vertex_indices list (nor vertex_index)");
    if (v->count > PLY_MAX_VERTICES)
        return s_fail(P, DIAG_ELIMIT, v->line, "vertex count %llu exceeds the limit of %u",
                      (unsigned long long)v->count, (unsigned)PLY_MAX_VERTICES);
    /* every face yields at least one triangle */
    if (f->count > PLY_MAX_TRIANGLES)
        return s_fail(P, DIAG_ELIMIT, f->line, "face count %llu exceeds the limit of %u triangles",
                      (unsigned long long)f->count, (unsigned)PLY_MAX_TRIANGLES);
    return 0;
}

/* Parses the header; on success P->p is the first body byte and P->line the line of
 * end_header. */
static int s_parse_header(struct s_ply *P)
{
    size_t len = (size_t)(P->end - P->buf);
    if (len == 0)
        return s_fail(P, DIAG_EINPUT, 0, "empty file, not a PLY file");
    if (len < 3 || memcmp(P->buf, "ply", 3) != 0)
        return s_fail(P, DIAG_EINPUT, 1, "not a PLY file (it does not start with 'ply')");
    int over_limit = len > PLY_MAX_HEADER_BYTES;
    const uint8_t *hend = P->buf + (over_limit ? PLY_MAX_HEADER_BYTES : len);
    const uint8_t *p = P->buf;
    int have_format = 0;
    for (P->line = 1;; P->line++) {
        const uint8_t *nl = memchr(p, '\n', (size_t)(hend - p));
        const uint8_t *eol = nl ? nl : hend;
        struct s_str w[S_MAX_WORDS];
        int nw = s_split(p, eol, w, S_MAX_WORDS);
        if (!nl) {
            if (over_limit)
                return s_fail(P, DIAG_ELIMIT, P->line,
                              "header is longer than %d bytes (no end_header within the limit)",
                              PLY_MAX_HEADER_BYTES);
            if (nw == 1 && s_eq(w[0], "end_header"))
                return s_fail(P, DIAG_EINPUT, P->line, "end_header is not followed by a newline");
            return s_fail(P, DIAG_EINPUT, P->line,
                          "file ends inside the header (no end_header line)");
        }
        p = nl + 1;
        /* comments may have any number of words (w[0] is set even when nw < 0) */
        if (nw != 0 && (s_eq(w[0], "comment") || s_eq(w[0], "obj_info")) && P->line > 1)
            continue;
        if (nw < 0)
            return s_fail(P, DIAG_EINPUT, P->line, "header line has more than %d words",
                          S_MAX_WORDS);
        if (P->line == 1) {
            if (nw != 1 || !s_eq(w[0], "ply"))
                return s_fail(P, DIAG_EINPUT, 1, "not a PLY file (first line is not 'ply')");
            continue;
        }
        if (nw == 0)
            continue;
        int rc = 0;
        if (s_eq(w[0], "end_header")) {
            if (nw != 1)
                return s_fail(P, DIAG_EINPUT, P->line, "unexpected words after end_header");
            break;
        } else if (s_eq(w[0], "format")) {
            rc = s_header_format(P, w, nw, &have_format);
        } else if (s_eq(w[0], "element")) {
            rc = s_header_element(P, w, nw);
        } else if (s_eq(w[0], "property")) {
            rc = s_header_property(P, w, nw);
        } else {
            return s_fail(P, DIAG_EINPUT, P->line, "unknown header keyword '%.*s'", S_QUOTE(w[0]));
        }
        if (rc)
            return rc;
    }
    /* The body starts right after the end_header line's own terminator ("\n" or
     * "\r\n"): binary data may itself begin with 0x0A or 0x0D. */
    P->p = p;
    if (!have_format)
        return s_fail(P, DIAG_EINPUT, P->line, "no format line in the header");
    return s_header_check(P, P->line);
}

/* Least bytes (binary) or values (ascii) one record of `e` can take; with
 * `valid_face`, also the three indices every acceptable face has. */
static uint64_t s_min_record(const struct s_ply *P, const struct s_elem *e, int valid_face)
{
    uint64_t n = 0;
    int ascii = P->format == S_ASCII;
    for (size_t i = 0; i < e->nprops; i++) {
        const struct s_prop *pr = &P->props[e->first_prop + i];
        if (pr->count_type == S_T_NONE) {
            n += ascii ? 1 : s_type_size[pr->type];
        } else {
            n += ascii ? 1 : s_type_size[pr->count_type];
            if (valid_face && pr->role == S_R_FACE)
                n += 3 * (uint64_t)(ascii ? 1 : s_type_size[pr->type]);
        }
    }
    return n;
}

/* How many records of `e` the bytes after the header can hold (plus one), at most its
 * count. Arrays are allocated to this size, not to the declared count, so a count the
 * bytes cannot back never becomes a big allocation; a file that promises more records
 * than that is truncated, which the reader then reports at the record where the bytes
 * run out. An ascii value takes at least one byte. */
static size_t s_cap_by_bytes(const struct s_ply *P, const struct s_elem *e, int valid_face)
{
    uint64_t min = s_min_record(P, e, valid_face);
    uint64_t fit = (uint64_t)(P->end - P->p) / (min ? min : 1) + 1;
    return (size_t)(e->count < fit ? e->count : fit);
}

/* ---------------------------------------------------------------- shared body helpers */

static int s_truncated(struct s_ply *P, const struct s_elem *e, uint64_t ri)
{
    return s_fail(P, DIAG_EINPUT, s_body_line(P), "truncated: file ends in %.*s %llu of %llu",
                  S_QUOTE(e->name), (unsigned long long)ri, (unsigned long long)e->count);
}

/* Stores coordinate `axis` of vertex `vi`, refusing NaN, infinities and values beyond
 * the float range. */
static int s_store_coord(struct s_ply *P, uint64_t vi, int axis, double v)
{
    if (vi >= P->pos_cap)
        return s_truncated(P, P->vertex, vi);
    if (!(fabs(v) <= FLT_MAX)) {
        if (isfinite(v))
            return s_fail(P, DIAG_EINPUT, s_body_line(P),
                          "vertex %llu has a coordinate (%g) outside the float range",
                          (unsigned long long)vi, v);
        return s_fail(P, DIAG_EINPUT, s_body_line(P), "vertex %llu has a non-finite coordinate",
                      (unsigned long long)vi);
    }
    P->pos[3 * vi + (uint64_t)axis] = (float)v;
    return 0;
}

/* Scans vertices [first, first+n) for NaN or infinity (exponent bits all ones). */
static int s_check_finite(struct s_ply *P, size_t first, size_t n)
{
    const float *f = P->pos + 3 * first;
    size_t total = 3 * n;
    for (size_t i = 0; i < total; i += S_FINITE_BLOCK) {
        size_t m = total - i < S_FINITE_BLOCK ? total - i : S_FINITE_BLOCK;
        uint32_t bad = 0;
        for (size_t j = 0; j < m; j++) {
            uint32_t b;
            memcpy(&b, &f[i + j], sizeof b);
            bad |= (b & 0x7f800000u) == 0x7f800000u;
        }
        if (!bad)
            continue;
        for (size_t j = 0; j < m; j++)
            if (!isfinite(f[i + j]))
                return s_fail(P, DIAG_EINPUT, s_body_line(P),
                              "vertex %zu has a non-finite coordinate", first + (i + j) / 3);
    }
    return 0;
}

static int s_check_face_count(struct s_ply *P, uint64_t fi, int64_t n)
{
    if (n < 3)
        return s_fail(P, DIAG_EINPUT, s_body_line(P),
                      "face %llu has %lld vertices (a face needs at least 3)",
                      (unsigned long long)fi, (long long)n);
    if (n > PLY_MAX_FACE_VERTICES)
        return s_fail(P, DIAG_ELIMIT, s_body_line(P),
                      "face %llu has %lld vertices, more than the limit of %d",
                      (unsigned long long)fi, (long long)n, PLY_MAX_FACE_VERTICES);
    return 0;
}

static int s_check_index(struct s_ply *P, uint64_t fi, int64_t v, uint32_t *out)
{
    if (v < 0)
        return s_fail(P, DIAG_EINPUT, s_body_line(P),
                      "face %llu has a negative vertex index (%lld)", (unsigned long long)fi,
                      (long long)v);
    if ((uint64_t)v >= P->nverts)
        return s_fail(P, DIAG_EINPUT, s_body_line(P),
                      "face %llu index %lld is out of range (%u vertices)", (unsigned long long)fi,
                      (long long)v, (unsigned)P->nverts);
    *out = (uint32_t)v;
    return 0;
}

/* Appends the fan (ix0 ix1 ix2, ix0 ix2 ix3, ...) of an n-gon, n >= 3. */
static int s_emit_fan(struct s_ply *P, uint64_t fi, const uint32_t *ix, size_t n)
{
    size_t add = n - 2;
    if (P->ntris + add > PLY_MAX_TRIANGLES)
        return s_fail(P, DIAG_ELIMIT, s_body_line(P),
                      "face %llu takes the mesh past the limit of %u triangles",
                      (unsigned long long)fi, (unsigned)PLY_MAX_TRIANGLES);
    if (P->ntris + add > P->tris_cap) {
        size_t cap = P->tris_cap ? 2 * P->tris_cap : 64;
        if (cap < P->ntris + add)
            cap = P->ntris + add;
        if (cap > PLY_MAX_TRIANGLES)
            cap = PLY_MAX_TRIANGLES;
        P->tris = xreallocarray(P->tris, cap, 3 * sizeof *P->tris);
        P->tris_cap = cap;
    }
    uint32_t *t = P->tris + 3 * P->ntris;
    for (size_t k = 1; k + 1 < n; k++, t += 3) {
        t[0] = ix[0];
        t[1] = ix[k];
        t[2] = ix[k + 1];
    }
    P->ntris += add;
    return 0;
}

/* ---------------------------------------------------------------- binary body */

static inline uint16_t s_ld16(const uint8_t *p, int be)
{
    return be ? (uint16_t)(p[0] << 8 | p[1]) : (uint16_t)(p[0] | p[1] << 8);
}

static inline uint32_t s_ld32(const uint8_t *p, int be)
{
    return be ? (uint32_t)p[0] << 24 | (uint32_t)p[1] << 16 | (uint32_t)p[2] << 8 | p[3]
              : (uint32_t)p[3] << 24 | (uint32_t)p[2] << 16 | (uint32_t)p[1] << 8 | p[0];
}

static inline uint64_t s_ld64(const uint8_t *p, int be)
{
    uint64_t a = s_ld32(p, be), b = s_ld32(p + 4, be);
    return be ? a << 32 | b : b << 32 | a;
}

/* An integer-typed value at p. */
static int64_t s_get_int(const uint8_t *p, int type, int be)
{
    switch (type) {
    case S_T_I8:
        return (int8_t)p[0];
    case S_T_U8:
        return p[0];
    case S_T_I16:
        return (int16_t)s_ld16(p, be);
    case S_T_U16:
        return s_ld16(p, be);
    case S_T_I32:
        return (int32_t)s_ld32(p, be);
    case S_T_U32:
        return s_ld32(p, be);
    default:
        return 0; /* float types are refused for counts and indices by the header */
    }
}

/* Any-typed value at p, as a double (exact for every PLY scalar type). */
static double s_get_num(const uint8_t *p, int type, int be)
{
    if (type == S_T_F32) {
        uint32_t b = s_ld32(p, be);
        float f;
        memcpy(&f, &b, sizeof f);
        return f;
    }
    if (type == S_T_F64) {
        uint64_t b = s_ld64(p, be);
        double v;
        memcpy(&v, &b, sizeof v);
        return v;
    }
    return (double)s_get_int(p, type, be);
}

/* Reads record `ri` of `e` at P->p, property by property: the general path every
 * layout can take, and the fallback of the fast loops. */
static int s_bin_record(struct s_ply *P, const struct s_elem *e, uint64_t ri)
{
    const uint8_t *p = P->p, *end = P->end;
    const int be = P->be;
    for (size_t k = 0; k < e->nprops; k++) {
        const struct s_prop *pr = &P->props[e->first_prop + k];
        size_t isz = s_type_size[pr->type];
        if (pr->count_type == S_T_NONE) {
            if ((size_t)(end - p) < isz)
                return s_truncated(P, e, ri);
            if (pr->role != S_R_SKIP) {
                int rc = s_store_coord(P, ri, pr->role - S_R_X, s_get_num(p, pr->type, be));
                if (rc)
                    return rc;
            }
            p += isz;
            continue;
        }
        size_t csz = s_type_size[pr->count_type];
        if ((size_t)(end - p) < csz)
            return s_truncated(P, e, ri);
        int64_t n = s_get_int(p, pr->count_type, be);
        p += csz;
        if (pr->role == S_R_FACE) {
            int rc = s_check_face_count(P, ri, n);
            if (rc)
                return rc;
            if ((size_t)(end - p) / isz < (uint64_t)n)
                return s_truncated(P, e, ri);
            uint32_t ix[PLY_MAX_FACE_VERTICES];
            for (int64_t j = 0; j < n; j++, p += isz) {
                rc = s_check_index(P, ri, s_get_int(p, pr->type, be), &ix[j]);
                if (rc)
                    return rc;
            }
            rc = s_emit_fan(P, ri, ix, (size_t)n);
            if (rc)
                return rc;
        } else {
            if (n < 0)
                return s_fail(
                    P, DIAG_EINPUT, 0, "%.*s %llu has a negative count (%lld) for list '%.*s'",
                    S_QUOTE(e->name), (unsigned long long)ri, (long long)n, S_QUOTE(pr->name));
            if ((size_t)(end - p) / isz < (uint64_t)n)
                return s_truncated(P, e, ri);
            p += (size_t)n * isz;
        }
    }
    P->p = p;
    return 0;
}

/* Size of one record if `e` has only scalar properties, else 0. */
static size_t s_fixed_size(const struct s_ply *P, const struct s_elem *e)
{
    size_t n = 0;
    for (size_t i = 0; i < e->nprops; i++) {
        const struct s_prop *pr = &P->props[e->first_prop + i];
        if (pr->count_type != S_T_NONE)
            return 0;
        n += s_type_size[pr->type];
    }
    return n;
}

/* Vertices of a fixed-size layout: one memcpy for packed little-endian float x y z on
 * a little-endian host, else a strided loop over the three coordinates. */
static int s_bin_vertices_fixed(struct s_ply *P, const struct s_elem *e, size_t stride)
{
    size_t off[3] = {0, 0, 0}, o = 0;
    int type[3] = {S_T_NONE, S_T_NONE, S_T_NONE};
    for (size_t i = 0; i < e->nprops; i++) {
        const struct s_prop *pr = &P->props[e->first_prop + i];
        if (pr->role != S_R_SKIP) {
            off[pr->role - S_R_X] = o;
            type[pr->role - S_R_X] = pr->type;
        }
        o += s_type_size[pr->type];
    }
    size_t n = (size_t)e->count;
    size_t avail = (size_t)(P->end - P->p) / stride;
    if (avail < n)
        return s_truncated(P, e, avail);
    if (n > P->pos_cap) /* cannot happen: the cap admits every record the bytes hold */
        return s_truncated(P, e, P->pos_cap);
    const uint8_t *p = P->p;
    if (S_HOST_LITTLE_ENDIAN && !P->be && stride == 12 && type[0] == S_T_F32 &&
        type[1] == S_T_F32 && type[2] == S_T_F32 && off[0] == 0 && off[1] == 4 && off[2] == 8) {
        memcpy(P->pos, p, 12 * n);
        P->p = p + 12 * n;
        return s_check_finite(P, 0, n);
    }
    const int be = P->be;
    for (size_t i = 0; i < n; i++, p += stride)
        for (int a = 0; a < 3; a++) {
            int rc = s_store_coord(P, i, a, s_get_num(p + off[a], type[a], be));
            if (rc)
                return rc;
        }
    P->p = p;
    return 0;
}

/* Faces whose only property is "list uchar|char int|uint": triangles in a tight loop,
 * anything else (another count, a bad index, a full array) through s_bin_record. */
static int s_bin_faces_fast(struct s_ply *P, const struct s_elem *e)
{
    const int be = P->be;
    const uint32_t nv = P->nverts;
    const uint8_t *p = P->p;
    const uint8_t *const end = P->end;
    uint32_t *tris = P->tris;
    size_t nt = P->ntris, cap = P->tris_cap;
    for (uint64_t fi = 0; fi < e->count; fi++) {
        if (end - p >= 13 && p[0] == 3 && nt < cap) {
            uint32_t a = s_ld32(p + 1, be), b = s_ld32(p + 5, be), c = s_ld32(p + 9, be);
            if (a < nv && b < nv && c < nv) {
                uint32_t *t = tris + 3 * nt++;
                t[0] = a;
                t[1] = b;
                t[2] = c;
                p += 13;
                continue;
            }
        }
        P->p = p;
        P->ntris = nt;
        int rc = s_bin_record(P, e, fi);
        if (rc)
            return rc;
        p = P->p;
        tris = P->tris;
        nt = P->ntris;
        cap = P->tris_cap;
    }
    P->p = p;
    P->ntris = nt;
    return 0;
}

static int s_bin_element(struct s_ply *P, const struct s_elem *e)
{
    size_t fixed = s_fixed_size(P, e);
    if (e->kind == S_K_VERTEX && fixed)
        return s_bin_vertices_fixed(P, e, fixed);
    if (e->kind == S_K_FACE && e->nprops == 1) {
        const struct s_prop *pr = &P->props[e->first_prop];
        if ((pr->count_type == S_T_U8 || pr->count_type == S_T_I8) &&
            (pr->type == S_T_I32 || pr->type == S_T_U32))
            return s_bin_faces_fast(P, e);
    }
    if (e->kind == S_K_OTHER && fixed) {
        size_t avail = (size_t)(P->end - P->p) / fixed;
        if (avail < e->count)
            return s_truncated(P, e, avail);
        P->p += (size_t)e->count * fixed;
        return 0;
    }
    for (uint64_t ri = 0; ri < e->count; ri++) {
        int rc = s_bin_record(P, e, ri);
        if (rc)
            return rc;
    }
    return 0;
}

/* ---------------------------------------------------------------- ascii body */

/* Next whitespace-separated token; counts lines. Returns 0 at the end of the input. */
static int s_tok(struct s_ply *P, struct s_str *t)
{
    const uint8_t *p = P->p, *end = P->end;
    for (;; p++) {
        if (p == end) {
            P->p = p;
            return 0;
        }
        if (*p == '\n')
            P->line++;
        else if (!s_is_space(*p))
            break;
    }
    const uint8_t *s = p;
    while (p < end && !s_is_space(*p))
        p++;
    t->s = (const char *)s;
    t->n = (size_t)(p - s);
    P->p = p;
    return 1;
}

/* Plain decimal [+-]digits[.digits][(e|E)[+-]digits] split into sign, up to 19
 * significant digits and a power of ten. Returns -1 for anything else (more digits,
 * inf, nan, hex, junk), which the caller hands to strtod. */
static int s_decimal_split(struct s_str t, int *neg, uint64_t *mant, int *exp10)
{
    const char *s = t.s;
    size_t n = t.n, i = 0;
    uint64_t m = 0;
    int nd = 0, any = 0;
    long e = 0;
    if (n > S_MAX_NUMBER_CHARS)
        return -1;
    *neg = 0;
    if (i < n && (s[i] == '-' || s[i] == '+'))
        *neg = s[i++] == '-';
    for (; i < n && s[i] >= '0' && s[i] <= '9'; i++) {
        any = 1;
        if (m == 0 && s[i] == '0')
            continue;
        if (nd == 19)
            return -1;
        m = m * 10 + (uint64_t)(s[i] - '0');
        nd++;
    }
    if (i < n && s[i] == '.') {
        for (i++; i < n && s[i] >= '0' && s[i] <= '9'; i++) {
            any = 1;
            e--;
            if (m == 0 && s[i] == '0')
                continue;
            if (nd == 19)
                return -1;
            m = m * 10 + (uint64_t)(s[i] - '0');
            nd++;
        }
    }
    if (!any)
        return -1;
    if (i < n && (s[i] == 'e' || s[i] == 'E')) {
        int eneg = 0;
        long x = 0;
        i++;
        if (i < n && (s[i] == '-' || s[i] == '+'))
            eneg = s[i++] == '-';
        if (i == n || s[i] < '0' || s[i] > '9')
            return -1;
        for (; i < n && s[i] >= '0' && s[i] <= '9'; i++)
            if (x < 100000)
                x = x * 10 + (s[i] - '0');
        e += eneg ? -x : x;
    }
    if (i != n)
        return -1;
    *mant = m;
    *exp10 = (int)e;
    return 0;
}

/* Copies a token into a NUL-terminated buffer for strtod/strtof. */
static int s_token_cstr(struct s_str t, char *buf)
{
    if (t.n > S_MAX_NUMBER_CHARS)
        return -1;
    memcpy(buf, t.s, t.n);
    buf[t.n] = '\0';
    return 0;
}

/* A float exactly as strtof would give it. The fast path is exact: a mantissa below
 * 2^24 and a power of ten up to 10^10 are both floats, and one IEEE multiply or divide
 * rounds correctly. Returns -1 if the token is not a number. */
static int s_parse_f32(struct s_str t, float *out)
{
    int neg, e;
    uint64_t m;
    if (S_FAST_DECIMAL && s_decimal_split(t, &neg, &m, &e) == 0) {
        static const float pow10f[] = {1e0f, 1e1f, 1e2f, 1e3f, 1e4f, 1e5f,
                                       1e6f, 1e7f, 1e8f, 1e9f, 1e10f};
        if (m == 0) {
            *out = neg ? -0.0f : 0.0f;
            return 0;
        }
        if (m <= (1u << 24) && e >= -10 && e <= 10) {
            float f = (float)m;
            f = e < 0 ? f / pow10f[-e] : f * pow10f[e];
            *out = neg ? -f : f;
            return 0;
        }
    }
    char buf[S_MAX_NUMBER_CHARS + 1], *endp;
    if (s_token_cstr(t, buf) != 0)
        return -1;
    *out = strtof(buf, &endp);
    return endp == buf + t.n && t.n > 0 ? 0 : -1;
}

/* A double exactly as strtod would give it (the same fast path with 2^53 and 10^22). */
static int s_parse_f64(struct s_str t, double *out)
{
    int neg, e;
    uint64_t m;
    if (S_FAST_DECIMAL && s_decimal_split(t, &neg, &m, &e) == 0) {
        static const double pow10d[] = {1e0,  1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,
                                        1e8,  1e9,  1e10, 1e11, 1e12, 1e13, 1e14, 1e15,
                                        1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22};
        if (m == 0) {
            *out = neg ? -0.0 : 0.0;
            return 0;
        }
        if (m <= ((uint64_t)1 << 53) && e >= -22 && e <= 22) {
            double v = (double)m;
            v = e < 0 ? v / pow10d[-e] : v * pow10d[e];
            *out = neg ? -v : v;
            return 0;
        }
    }
    char buf[S_MAX_NUMBER_CHARS + 1], *endp;
    if (s_token_cstr(t, buf) != 0)
        return -1;
    *out = strtod(buf, &endp);
    return endp == buf + t.n && t.n > 0 ? 0 : -1;
}

/* [+-]digits into an int64; -1 if malformed or out of int64 range. */
static int s_parse_i64(struct s_str t, int64_t *out)
{
    size_t i = 0;
    int neg = 0;
    uint64_t v = 0;
    if (i < t.n && (t.s[i] == '-' || t.s[i] == '+'))
        neg = t.s[i++] == '-';
    if (i == t.n)
        return -1;
    for (; i < t.n; i++) {
        unsigned c = (unsigned char)t.s[i] - '0';
        if (c > 9 || v > ((uint64_t)INT64_MAX - c) / 10)
            return -1;
        v = v * 10 + c;
    }
    *out = neg ? -(int64_t)v : (int64_t)v;
    return 0;
}

static int s_int_fits(int64_t v, int type)
{
    switch (type) {
    case S_T_I8:
        return v >= INT8_MIN && v <= INT8_MAX;
    case S_T_U8:
        return v >= 0 && v <= UINT8_MAX;
    case S_T_I16:
        return v >= INT16_MIN && v <= INT16_MAX;
    case S_T_U16:
        return v >= 0 && v <= UINT16_MAX;
    case S_T_I32:
        return v >= INT32_MIN && v <= INT32_MAX;
    case S_T_U32:
        return v >= 0 && v <= (int64_t)UINT32_MAX;
    default:
        return 0;
    }
}

/* An integer of the given type (a list count, an index, an integer coordinate). */
static int s_ascii_int(struct s_ply *P, const struct s_elem *e, uint64_t ri,
                       const struct s_prop *pr, int type, struct s_str t, int64_t *out)
{
    if (s_parse_i64(t, out) != 0)
        return s_fail(P, DIAG_EINPUT, P->line, "malformed integer '%.*s' in %.*s %llu", S_QUOTE(t),
                      S_QUOTE(e->name), (unsigned long long)ri);
    if (!s_int_fits(*out, type))
        return s_fail(P, DIAG_EINPUT, P->line,
                      "value %lld in %.*s %llu does not fit the type '%s' of property '%.*s'",
                      (long long)*out, S_QUOTE(e->name), (unsigned long long)ri, s_type_label[type],
                      S_QUOTE(pr->name));
    return 0;
}

static int s_ascii_coord(struct s_ply *P, const struct s_elem *e, uint64_t ri,
                         const struct s_prop *pr, struct s_str t)
{
    int axis = pr->role - S_R_X;
    if (pr->type == S_T_F32) {
        float f;
        if (s_parse_f32(t, &f) != 0)
            return s_fail(P, DIAG_EINPUT, P->line, "malformed number '%.*s' in vertex %llu",
                          S_QUOTE(t), (unsigned long long)ri);
        if (!isfinite(f))
            return s_fail(P, DIAG_EINPUT, P->line, "vertex %llu has a non-finite coordinate",
                          (unsigned long long)ri);
        if (ri >= P->pos_cap)
            return s_truncated(P, e, ri);
        P->pos[3 * ri + (uint64_t)axis] = f;
        return 0;
    }
    if (pr->type == S_T_F64) {
        double v;
        if (s_parse_f64(t, &v) != 0)
            return s_fail(P, DIAG_EINPUT, P->line, "malformed number '%.*s' in vertex %llu",
                          S_QUOTE(t), (unsigned long long)ri);
        return s_store_coord(P, ri, axis, v);
    }
    int64_t v;
    int rc = s_ascii_int(P, e, ri, pr, pr->type, t, &v);
    if (rc)
        return rc;
    if (ri >= P->pos_cap)
        return s_truncated(P, e, ri);
    P->pos[3 * ri + (uint64_t)axis] = (float)v;
    return 0;
}

static int s_ascii_element(struct s_ply *P, const struct s_elem *e)
{
    struct s_str t;
    for (uint64_t ri = 0; ri < e->count; ri++) {
        for (size_t k = 0; k < e->nprops; k++) {
            const struct s_prop *pr = &P->props[e->first_prop + k];
            int rc = 0;
            if (!s_tok(P, &t))
                return s_truncated(P, e, ri);
            if (pr->count_type == S_T_NONE) {
                if (pr->role != S_R_SKIP)
                    rc = s_ascii_coord(P, e, ri, pr, t);
                if (rc)
                    return rc;
                continue;
            }
            int64_t n;
            rc = s_ascii_int(P, e, ri, pr, pr->count_type, t, &n);
            if (rc)
                return rc;
            if (pr->role == S_R_FACE) {
                uint32_t ix[PLY_MAX_FACE_VERTICES];
                rc = s_check_face_count(P, ri, n);
                for (int64_t j = 0; !rc && j < n; j++) {
                    int64_t v;
                    if (!s_tok(P, &t))
                        return s_truncated(P, e, ri);
                    rc = s_ascii_int(P, e, ri, pr, pr->type, t, &v);
                    if (!rc)
                        rc = s_check_index(P, ri, v, &ix[j]);
                }
                if (!rc)
                    rc = s_emit_fan(P, ri, ix, (size_t)n);
                if (rc)
                    return rc;
            } else {
                if (n < 0)
                    return s_fail(P, DIAG_EINPUT, P->line,
                                  "%.*s %llu has a negative count (%lld) for list '%.*s'",
                                  S_QUOTE(e->name), (unsigned long long)ri, (long long)n,
                                  S_QUOTE(pr->name));
                for (int64_t j = 0; j < n; j++)
                    if (!s_tok(P, &t))
                        return s_truncated(P, e, ri);
            }
        }
    }
    return 0;
}

/* ---------------------------------------------------------------- API */

int ply_parse(const void *buf, size_t len, const char *name, struct ply_mesh *out, struct diag *d)
{
    assert(out && (buf || len == 0));
    memset(out, 0, sizeof *out);
    struct s_ply P;
    memset(&P, 0, sizeof P);
    P.buf = buf ? buf : (const uint8_t *)"";
    P.end = P.buf + len;
    P.p = P.buf;
    P.name = name;
    P.d = d;

    int rc = s_parse_header(&P);
    if (rc)
        goto cleanup;

    /* Both counts are within the limits; the arrays are also bounded by the bytes. */
    P.nverts = (uint32_t)P.vertex->count;
    P.pos_cap = s_cap_by_bytes(&P, P.vertex, 0);
    if (P.pos_cap)
        P.pos = xmallocarray(P.pos_cap, 3 * sizeof *P.pos);
    P.tris_cap = s_cap_by_bytes(&P, P.face, 1);
    if (P.tris_cap)
        P.tris = xmallocarray(P.tris_cap, 3 * sizeof *P.tris);

    if (P.format == S_ASCII)
        P.line++; /* the body starts on the line after end_header */
    for (size_t i = 0; i < P.nelems; i++) {
        const struct s_elem *e = &P.elems[i];
        if (e->nprops == 0 || e->count == 0)
            continue;
        rc = P.format == S_ASCII ? s_ascii_element(&P, e) : s_bin_element(&P, e);
        if (rc)
            goto cleanup;
    }
    struct s_str t;
    if (P.format == S_ASCII && s_tok(&P, &t)) {
        rc = s_fail(&P, DIAG_EINPUT, P.line, "unexpected data after the last element: '%.*s'",
                    S_QUOTE(t));
        goto cleanup;
    }
    /* Binary files may carry trailing bytes after the last element; they are ignored. */

    if (P.ntris < P.tris_cap) {
        if (P.ntris) {
            P.tris = xreallocarray(P.tris, P.ntris, 3 * sizeof *P.tris);
        } else {
            free(P.tris);
            P.tris = NULL;
        }
    }
    if (P.pos_cap < P.nverts) { /* cannot happen: storing vertex pos_cap fails first */
        rc = s_truncated(&P, P.vertex, P.pos_cap);
        goto cleanup;
    }
    out->nverts = P.nverts;
    out->ntris = (uint32_t)P.ntris;
    out->pos = P.pos;
    out->tris = P.tris;
    P.pos = NULL;
    P.tris = NULL;
    rc = 0;

cleanup:
    free(P.elems);
    free(P.props);
    free(P.pos);
    free(P.tris);
    return rc;
}

int ply_load_file(const char *path, struct ply_mesh *out, struct diag *d)
{
    char *buf = NULL;
    size_t len = 0;
    memset(out, 0, sizeof *out);
    int rc = fileio_read_all(path, FILEIO_MAX_READ, &buf, &len, d);
    if (rc == 0)
        rc = ply_parse(buf, len, path, out, d);
    free(buf);
    return rc;
}

void ply_mesh_release(struct ply_mesh *m)
{
    if (!m)
        return;
    free(m->pos);
    free(m->tris);
    memset(m, 0, sizeof *m);
}
