/* core/scene_file.c: the CENG795 scene loader; see scene_file.h and
 * docs/FORMAT.md (the section numbers below are its own).
 *
 * libxml2 builds the tree of an XML file (XML_PARSE_NONET: no network; its own
 * errors are captured, never printed), scene_json.c the same tree of a JSON file;
 * this file walks it by tag name. Definitions that
 * others refer to by id (transformations, materials, vertices, meshes) are
 * read first, whatever their position in the file (§2). */
#include "core/scene_file.h"

#include <ctype.h>
#include <errno.h>
#include <float.h>
#include <limits.h>
#include <math.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include <libxml/parser.h>
#include <libxml/tree.h>

#include "base/fileio.h"
#include "base/hashmap.h"
#include "base/xmalloc.h"
#include "core/ply.h"
#include "core/scene_json.h"

/* Largest scene file accepted: inline vertex data of the largest course
 * scenes is under 5 MB; 1 GiB leaves room and still bounds memory. */
#define SCENE_FILE_MAX_BYTES ((size_t)1 << 30)

/* ---- id maps: int key -> int value (base/hashmap.h) ---------------------- */

/* Value for key, or -1. A map not made yet is empty. */
static int s_idmap_get(struct hashmap *const *m, int key)
{
    uint64_t v;
    if (!*m || !hashmap_get_u64(*m, (uint32_t)key, &v))
        return -1;
    return (int)(int64_t)v;
}

static void s_idmap_put(struct hashmap **m, int key, int val)
{
    if (!*m)
        *m = hashmap_new();
    hashmap_put_u64(*m, (uint32_t)key, (uint64_t)(int64_t)val);
}

/* ---- parse state ------------------------------------------------------------ */

enum { S_XF_T, S_XF_S, S_XF_R, S_XF_C, S_XF_KINDS };
static const char s_xf_letter[S_XF_KINDS] = {'t', 's', 'r', 'c'};
static const char *const s_xf_name[S_XF_KINDS] = {"Translation", "Scaling", "Rotation",
                                                  "Composite"};

struct s_xf {
    mat4 m;
    long line;
    double vals[16];
    int nvals;
};

/* A Mesh or MeshInstance, for resolving baseMeshId chains (§10). */
struct s_base {
    int id;
    long line;
    int is_instance;
    int mesh;     /* Mesh: index into scene meshes */
    int material; /* index, or -1 (instance: inherit) */
    int smooth;
    mat4 local; /* the element's own Transformations */
    int base_id, reset;
    /* resolved */
    int state; /* 0 new, 1 resolving, 2 done */
    int root_mesh, eff_material, eff_smooth;
    mat4 world;
};

struct s_parse {
    const char *name;
    struct diag *d;
    struct scene *s;
    scene_file_ply_fn ply;
    void *ply_ctx;
    struct s_xf *xf[S_XF_KINDS];
    struct hashmap *xf_ids[S_XF_KINDS];
    int nxf[S_XF_KINDS];
    struct hashmap *mat_ids; /* material id -> index */
    long *mat_lines;
    vec3 *verts;
    uint32_t nverts;
    int have_vertex_data;
    struct s_base *bases;
    int nbases;
    struct hashmap *base_ids; /* id -> index in bases, -2 when ambiguous */
    int32_t *remap;           /* scratch: global vertex -> local index, -1 */
};

/* Positions of elements and tokens: line * S_COLS + column. XML's parser gives
 * lines only, so column 0 there; a JSON position always has a column of 1 or more
 * (scene_json.h). */
#define S_COLS SCENE_JSON_COLS

static int s_pos_line(long pos) { return scene_json_pos_line(pos); }
static int s_pos_col(long pos) { return scene_json_pos_col(pos); }

static int s_err(struct s_parse *P, long line, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

static int s_err(struct s_parse *P, long line, const char *fmt, ...)
{
    char msg[DIAG_MSG_MAX];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    diag_set_at(P->d, DIAG_EINPUT, P->name, s_pos_line(line), s_pos_col(line), "%s", msg);
    return -1;
}

static int s_is(const xmlNode *n, const char *name)
{
    return n->type == XML_ELEMENT_NODE && xmlStrEqual(n->name, (const xmlChar *)name);
}

static const xmlNode *s_child(const xmlNode *parent, const char *name)
{
    for (const xmlNode *c = parent->children; c; c = c->next)
        if (s_is(c, name))
            return c;
    return NULL;
}

/* Position of an element (its start tag in XML, its value in JSON); 0 if unknown. */
static long s_line(const xmlNode *n)
{
    if (!n)
        return 0;
    if (scene_json_doc(n->doc))
        return scene_json_pos(n);
    long l = xmlGetLineNo((xmlNode *)n);
    return l > 0 ? l * S_COLS : 0;
}

/* Position of the text of an element: in JSON that of its string (the "_data" value or
 * the element's own), in XML the element's. */
static long s_text_line(const xmlNode *n)
{
    if (n && scene_json_doc(n->doc))
        for (const xmlNode *c = n->children; c; c = c->next)
            if (c->type == XML_TEXT_NODE)
                return scene_json_pos(c);
    return s_line(n);
}

/* Attribute value (caller frees with xmlFree) or NULL. */
static char *s_attr(const xmlNode *n, const char *name)
{
    return (char *)xmlGetProp((xmlNode *)n, (const xmlChar *)name);
}

/* ---- tokens with positions ------------------------------------------------- */

/* t.line is the position of the last token: in XML text it moves down a line at each
 * newline; in a JSON string (one line of the file) it moves along by characters. */
struct s_tok {
    const char *p;
    long line;
    size_t pend; /* JSON: length of the last token, not yet added to line */
};

/* pend of the tokens of an attribute value: they all keep the element's position */
#define S_TOK_FIXED ((size_t)-1)

static void s_tok_advance(struct s_tok *t, size_t cols)
{
    long col = s_pos_col(t->line);
    long add = (long)cols < S_COLS - 1 - col ? (long)cols : S_COLS - 1 - col;
    t->line += add;
}

/* Next whitespace-separated token; 0 at the end. */
static int s_tok_next(struct s_tok *t, const char **start, size_t *len)
{
    const char *p = t->p;
    int json = s_pos_col(t->line) != 0 && t->pend != S_TOK_FIXED;
    if (json) {
        s_tok_advance(t, t->pend);
        t->pend = 0;
    }
    while (*p && isspace((unsigned char)*p)) {
        if (json)
            s_tok_advance(t, 1);
        else if (*p == '\n')
            t->line += S_COLS;
        p++;
    }
    if (!*p) {
        t->p = p;
        return 0;
    }
    const char *s = p;
    while (*p && !isspace((unsigned char)*p))
        p++;
    *start = s;
    *len = (size_t)(p - s);
    if (json)
        t->pend = *len;
    else if (t->pend != S_TOK_FIXED)
        t->pend = 0;
    t->p = p;
    return 1;
}

/* Parses a float token; rejects trailing junk, NaN, infinities and values
 * outside the float range. */
static int s_tok_float(struct s_parse *P, const struct s_tok *t, const char *s, size_t len,
                       const char *what, float *out)
{
    char *e;
    errno = 0;
    double v = strtod(s, &e);
    if (e != s + len || len == 0)
        return s_err(P, t->line, "%s: '%.*s' is not a number", what, (int)(len > 40 ? 40 : len), s);
    if (!isfinite(v))
        return s_err(P, t->line, "%s: '%.*s' is not a finite number", what,
                     (int)(len > 40 ? 40 : len), s);
    if (fabs(v) > FLT_MAX)
        return s_err(P, t->line, "%s: %.*s is out of range", what, (int)(len > 40 ? 40 : len), s);
    *out = (float)v;
    return 0;
}

static int s_tok_long(struct s_parse *P, const struct s_tok *t, const char *s, size_t len,
                      const char *what, long lo, long hi, long *out)
{
    char *e;
    errno = 0;
    long v = strtol(s, &e, 10);
    if (e != s + len || len == 0)
        return s_err(P, t->line, "%s: '%.*s' is not an integer", what, (int)(len > 40 ? 40 : len),
                     s);
    if (errno == ERANGE || v < lo || v > hi)
        return s_err(P, t->line, "%s: %.*s is out of range (%ld..%ld)", what,
                     (int)(len > 40 ? 40 : len), s, lo, hi);
    *out = v;
    return 0;
}

/* Text of an element: its text and CDATA children joined, with each comment
 * replaced by a space and the comment's newlines, so that tokens keep their
 * line numbers and a comment separates tokens. Never NULL; caller frees with
 * free(). (xmlNodeGetContent drops comments, shifting every later line.) */
static char *s_text(const xmlNode *n)
{
    size_t len = 0;
    for (const xmlNode *c = n->children; c; c = c->next)
        if ((c->type == XML_TEXT_NODE || c->type == XML_CDATA_SECTION_NODE ||
             c->type == XML_COMMENT_NODE) &&
            c->content)
            len += strlen((const char *)c->content) + 1;
    char *out = xmalloc(len + 1), *w = out;
    for (const xmlNode *c = n->children; c; c = c->next) {
        if (!c->content)
            continue;
        const char *t = (const char *)c->content;
        if (c->type == XML_TEXT_NODE || c->type == XML_CDATA_SECTION_NODE) {
            size_t l = strlen(t);
            memcpy(w, t, l);
            w += l;
        } else if (c->type == XML_COMMENT_NODE) {
            *w++ = ' ';
            for (; *t; t++)
                if (*t == '\n')
                    *w++ = '\n';
        }
    }
    *w = '\0';
    return out;
}

/* Reads between min_n and max_n floats from element n into out; returns the
 * count or -1. */
static int s_floats_of(struct s_parse *P, const xmlNode *n, const char *what, float *out, int min_n,
                       int max_n)
{
    char *txt = s_text(n);
    if (!txt)
        return s_err(P, s_line(n), "%s is empty", what);
    struct s_tok t = {txt, s_text_line(n), 0};
    const char *s;
    size_t len;
    int k = 0, rc = 0;
    while (s_tok_next(&t, &s, &len)) {
        if (k == max_n) {
            rc =
                s_err(P, t.line, "%s has more than %d number%s", what, max_n, max_n > 1 ? "s" : "");
            break;
        }
        if (s_tok_float(P, &t, s, len, what, &out[k]) != 0) {
            rc = -1;
            break;
        }
        k++;
    }
    if (rc == 0 && k < min_n)
        rc = s_err(P, s_line(n), "%s needs %d number%s, found %d", what, min_n,
                   min_n > 1 ? "s" : "", k);
    free(txt);
    return rc ? -1 : k;
}

/* Required child with exactly n floats. */
static int s_req_floats(struct s_parse *P, const xmlNode *parent, const char *child,
                        const char *owner, float *out, int n)
{
    const xmlNode *c = s_child(parent, child);
    char what[160];
    snprintf(what, sizeof what, "%s of %s", child, owner);
    if (!c)
        return s_err(P, s_line(parent), "%s has no %s", owner, child);
    return s_floats_of(P, c, what, out, n, n) < 0 ? -1 : 0;
}

/* Optional child with exactly n floats: returns 1 if read, 0 if absent, -1. */
static int s_opt_floats(struct s_parse *P, const xmlNode *parent, const char *child,
                        const char *owner, float *out, int n)
{
    const xmlNode *c = s_child(parent, child);
    if (!c)
        return 0;
    char what[160];
    snprintf(what, sizeof what, "%s of %s", child, owner);
    return s_floats_of(P, c, what, out, n, n) < 0 ? -1 : 1;
}

static int s_single_long(struct s_parse *P, const xmlNode *n, const char *what, long lo, long hi,
                         long *out)
{
    char *txt = s_text(n);
    struct s_tok t = {txt ? txt : "", s_text_line(n), 0};
    const char *s;
    size_t len;
    int rc;
    if (!s_tok_next(&t, &s, &len))
        rc = s_err(P, s_line(n), "%s is empty", what);
    else if (s_tok_long(P, &t, s, len, what, lo, hi, out) != 0)
        rc = -1;
    else if (s_tok_next(&t, &s, &len))
        rc = s_err(P, t.line, "%s has more than one value", what);
    else
        rc = 0;
    if (txt)
        free(txt);
    return rc;
}

static vec3 s_v3(const float *f) { return vec3_make(f[0], f[1], f[2]); }

/* The id attribute of an element (required, integer). */
static int s_id(struct s_parse *P, const xmlNode *n, const char *kind, int *id)
{
    char *a = s_attr(n, "id");
    if (!a)
        return s_err(P, s_line(n), "%s has no id attribute", kind);
    char what[64];
    snprintf(what, sizeof what, "id of %s", kind);
    struct s_tok t = {a, s_line(n), S_TOK_FIXED};
    const char *s;
    size_t len;
    long v = 0;
    int rc = 0;
    if (!s_tok_next(&t, &s, &len) || s_tok_long(P, &t, s, len, what, INT_MIN, INT_MAX, &v))
        rc = P->d->code ? -1 : s_err(P, s_line(n), "%s has an empty id", kind);
    xmlFree(a);
    *id = (int)v;
    return rc;
}

/* ---- §9 transformations ------------------------------------------------------ */

static int s_read_transformations(struct s_parse *P, const xmlNode *block)
{
    for (const xmlNode *c = block->children; c; c = c->next) {
        if (c->type != XML_ELEMENT_NODE)
            continue;
        int kind = -1;
        for (int k = 0; k < S_XF_KINDS; k++)
            if (s_is(c, s_xf_name[k]))
                kind = k;
        if (kind < 0)
            continue;
        int id;
        if (s_id(P, c, s_xf_name[kind], &id))
            return -1;
        char what[64];
        snprintf(what, sizeof what, "%s %d", s_xf_name[kind], id);
        float f[16];
        int want = kind == S_XF_T || kind == S_XF_S ? 3 : kind == S_XF_R ? 4 : 16;
        if (s_floats_of(P, c, what, f, want, want) < 0)
            return -1;
        struct s_xf x;
        memset(&x, 0, sizeof x);
        x.line = s_line(c);
        x.nvals = want;
        for (int i = 0; i < want; i++)
            x.vals[i] = f[i];
        if (kind == S_XF_T)
            x.m = xform_translate(f[0], f[1], f[2]);
        else if (kind == S_XF_S)
            x.m = xform_scale(f[0], f[1], f[2]);
        else if (kind == S_XF_R) {
            if (!(f[1] != 0.0f || f[2] != 0.0f || f[3] != 0.0f))
                return s_err(P, x.line, "%s has a zero rotation axis", what);
            x.m = xform_rotate(f[0], f[1], f[2], f[3]);
        } else
            x.m = xform_from_rows(x.vals);
        int at = s_idmap_get(&P->xf_ids[kind], id);
        if (at >= 0) {
            /* §2: duplicate blocks repeat the same definitions; merge them */
            struct s_xf *old = &P->xf[kind][at];
            int same = 1;
            for (int i = 0; i < want; i++)
                same &= old->vals[i] == x.vals[i]; /* numerically: 0 == -0 */
            if (!same)
                return s_err(P, x.line,
                             "%s is defined twice with different values (first at line %d)", what,
                             s_pos_line(old->line));
            continue;
        }
        int n = P->nxf[kind];
        if ((n & (n - 1)) == 0)
            P->xf[kind] = xreallocarray(P->xf[kind], n ? 2 * (size_t)n : 8, sizeof x);
        P->xf[kind][n] = x;
        s_idmap_put(&P->xf_ids[kind], id, n);
        P->nxf[kind]++;
    }
    return 0;
}

/* Composes the optional <Transformations> child: "r1 t1 s2" applies left to
 * right, M = S2 T1 R1 (§9). */
static int s_transform_of(struct s_parse *P, const xmlNode *owner_node, const char *owner,
                          mat4 *out)
{
    *out = xform_identity();
    const xmlNode *c = s_child(owner_node, "Transformations");
    if (!c)
        return 0;
    char *txt = s_text(c);
    struct s_tok t = {txt ? txt : "", s_text_line(c), 0};
    const char *s;
    size_t len;
    int rc = 0;
    while (s_tok_next(&t, &s, &len)) {
        int kind = -1;
        for (int k = 0; k < S_XF_KINDS; k++)
            if (s[0] == s_xf_letter[k])
                kind = k;
        long id = 0;
        char *e;
        if (kind >= 0 && len > 1) {
            errno = 0;
            id = strtol(s + 1, &e, 10);
            if (e != s + len || errno)
                kind = -1;
        }
        if (kind < 0 || len < 2) {
            rc = s_err(P, t.line,
                       "Transformations of %s: '%.*s' is not a transformation reference "
                       "(t, s, r or c followed by an id)",
                       owner, (int)(len > 40 ? 40 : len), s);
            break;
        }
        int at = id >= INT_MIN && id <= INT_MAX ? s_idmap_get(&P->xf_ids[kind], (int)id) : -1;
        if (at < 0) {
            rc = s_err(P, t.line, "%s %ld referenced by %s is not defined", s_xf_name[kind], id,
                       owner);
            break;
        }
        *out = xform_mul(P->xf[kind][at].m, *out);
    }
    if (txt)
        free(txt);
    return rc;
}

/* ---- §7 materials ------------------------------------------------------------ */

static int s_read_materials(struct s_parse *P, const xmlNode *block)
{
    for (const xmlNode *c = block->children; c; c = c->next) {
        if (!s_is(c, "Material"))
            continue;
        struct material m;
        memset(&m, 0, sizeof m);
        if (s_id(P, c, "Material", &m.id))
            return -1;
        char owner[64];
        snprintf(owner, sizeof owner, "Material %d", m.id);
        if (s_idmap_get(&P->mat_ids, m.id) >= 0)
            return s_err(P, s_line(c), "%s is defined twice (first at line %d)", owner,
                         s_pos_line(P->mat_lines[s_idmap_get(&P->mat_ids, m.id)]));
        char *type = s_attr(c, "type");
        m.type = MATERIAL_PLAIN;
        if (type) {
            if (!strcmp(type, "mirror"))
                m.type = MATERIAL_MIRROR;
            else if (!strcmp(type, "conductor"))
                m.type = MATERIAL_CONDUCTOR;
            else if (!strcmp(type, "dielectric"))
                m.type = MATERIAL_DIELECTRIC;
            else {
                s_err(P, s_line(c), "%s has unknown type '%.40s' (mirror, conductor or dielectric)",
                      owner, type);
                xmlFree(type);
                return -1;
            }
            xmlFree(type);
        }
        float f[3];
        int r;
        m.phong = 1.0f;
        m.ior = 1.0f;
#define S_RGB(field, name)                                                                  \
    if ((r = s_opt_floats(P, c, name, owner, f, 3)) < 0)                                    \
        return -1;                                                                          \
    if (r) {                                                                                \
        m.field = s_v3(f);                                                                  \
        if (m.field.x < 0 || m.field.y < 0 || m.field.z < 0)                                \
            return s_err(P, s_line(s_child(c, name)), "%s of %s is negative", name, owner); \
    }
        S_RGB(ka, "AmbientReflectance")
        S_RGB(kd, "DiffuseReflectance")
        S_RGB(ks, "SpecularReflectance")
        S_RGB(km, "MirrorReflectance")
        S_RGB(absorption, "AbsorptionCoefficient")
#undef S_RGB
        if (s_opt_floats(P, c, "PhongExponent", owner, &m.phong, 1) < 0 ||
            s_opt_floats(P, c, "RefractionIndex", owner, &m.ior, 1) < 0 ||
            s_opt_floats(P, c, "AbsorptionIndex", owner, &m.kappa, 1) < 0)
            return -1;
        if (m.phong < 0.0f)
            return s_err(P, s_line(c), "PhongExponent of %s is negative", owner);
        if (m.type == MATERIAL_DIELECTRIC && !(m.ior > 0.0f))
            return s_err(P, s_line(c), "RefractionIndex of %s must be positive", owner);
        /* §7: untyped materials carry MirrorReflectance that must not reflect */
        if (m.type == MATERIAL_PLAIN)
            m.km = vec3_make(0.0f, 0.0f, 0.0f);
        int idx = scene_add_material(P->s, &m);
        s_idmap_put(&P->mat_ids, m.id, idx);
        P->mat_lines = xreallocarray(P->mat_lines, (size_t)idx + 1, sizeof *P->mat_lines);
        P->mat_lines[idx] = s_line(c);
    }
    return 0;
}

/* The <Material> child of an object: its index, or -1 with the error set. */
static int s_material_of(struct s_parse *P, const xmlNode *n, const char *owner, int required)
{
    const xmlNode *c = s_child(n, "Material");
    if (!c) {
        if (!required)
            return -2;
        return s_err(P, s_line(n), "%s has no Material", owner);
    }
    char what[96];
    snprintf(what, sizeof what, "Material of %s", owner);
    long id;
    if (s_single_long(P, c, what, INT_MIN, INT_MAX, &id))
        return -1;
    int idx = s_idmap_get(&P->mat_ids, (int)id);
    if (idx < 0)
        return s_err(P, s_line(c), "Material %ld referenced by %s is not defined", id, owner);
    return idx;
}

/* ---- §3 vertex data ------------------------------------------------------------ */

static int s_read_vertex_data(struct s_parse *P, const xmlNode *n)
{
    char *txt = s_text(n);
    struct s_tok t = {txt ? txt : "", s_text_line(n), 0};
    const char *s;
    size_t len;
    size_t cap = P->nverts, k = 3 * (size_t)P->nverts;
    float *f = (float *)(void *)P->verts;
    int rc = 0;
    long last_line = t.line;
    while (s_tok_next(&t, &s, &len)) {
        last_line = t.line;
        if (k / 3 >= SCENE_FILE_MAX_ITEMS) {
            rc = diag_set_at(P->d, DIAG_ELIMIT, P->name, s_pos_line(t.line), s_pos_col(t.line),
                             "VertexData has more than %u vertices", SCENE_FILE_MAX_ITEMS);
            break;
        }
        if (k == 3 * cap) {
            cap = cap ? 2 * cap : 1024;
            f = xreallocarray(f, cap, 3 * sizeof *f);
        }
        if (s_tok_float(P, &t, s, len, "VertexData", &f[k])) {
            rc = -1;
            break;
        }
        if (!(fabsf(f[k]) <= SCENE_FILE_MAX_COORD)) {
            rc = s_err(P, t.line,
                       "VertexData: %.*s is beyond the supported range of coordinates (%g)",
                       (int)(len > 40 ? 40 : len), s, SCENE_FILE_MAX_COORD);
            break;
        }
        k++;
    }
    if (!rc && k % 3)
        rc = s_err(P, last_line, "VertexData has %zu numbers, not a multiple of 3", k);
    if (txt)
        free(txt);
    P->verts = (vec3 *)(void *)f;
    P->nverts = (uint32_t)(k / 3);
    P->have_vertex_data = 1;
    return rc;
}

/* A 1-based vertex id (Center, Point, Indices, Faces): its 0-based index. */
static int s_vertex_ref(struct s_parse *P, long id, long line, const char *what, uint32_t *out)
{
    if (id < 1 || (uint64_t)id > P->nverts)
        return s_err(P, line, "%s: vertex %ld is out of range (VertexData has %u vertices)", what,
                     id, P->nverts);
    *out = (uint32_t)(id - 1);
    return 0;
}

static int s_single_vertex(struct s_parse *P, const xmlNode *n, const char *child,
                           const char *owner, vec3 *out)
{
    const xmlNode *c = s_child(n, child);
    if (!c)
        return s_err(P, s_line(n), "%s has no %s", owner, child);
    char what[96];
    snprintf(what, sizeof what, "%s of %s", child, owner);
    long id;
    uint32_t vi = 0;
    if (s_single_long(P, c, what, LONG_MIN, LONG_MAX, &id) ||
        s_vertex_ref(P, id, s_line(c), what, &vi))
        return -1;
    *out = P->verts[vi];
    return 0;
}

/* World-space range check: the box `local` (object space) under M must stay
 * finite and within SCENE_FILE_MAX_COORD. */
static int s_check_range(struct s_parse *P, long line, const char *owner, mat4 m, aabb local)
{
    if (aabb_is_empty(local))
        return 0;
    for (int c = 0; c < 8; c++) {
        vec3 p = vec3_make(c & 1 ? local.hi.x : local.lo.x, c & 2 ? local.hi.y : local.lo.y,
                           c & 4 ? local.hi.z : local.lo.z);
        /* in double: the float result may already be inf */
        for (int r = 0; r < 3; r++) {
            double v = m.m[r][0] * p.x + m.m[r][1] * p.y + m.m[r][2] * p.z + m.m[r][3];
            if (!(fabs(v) <= SCENE_FILE_MAX_COORD))
                return s_err(P, line,
                             "%s has a transformation that takes it beyond the supported range "
                             "of coordinates (%g)",
                             owner, SCENE_FILE_MAX_COORD);
        }
    }
    return 0;
}

static aabb s_mesh_bounds(const struct mesh *m)
{
    aabb b = aabb_empty();
    for (uint32_t i = 0; i < m->nverts; i++)
        b = aabb_extend(b, m->pos[i]);
    return b;
}

static int s_check_point(struct s_parse *P, long line, const char *owner, vec3 p)
{
    aabb b = {p, p};
    return s_check_range(P, line, owner, xform_identity(), b);
}

/* ---- §5 cameras ---------------------------------------------------------------- */

static int s_valid_image_name(const char *s)
{
    if (!*s || !strcmp(s, ".") || !strcmp(s, ".."))
        return 0;
    for (const char *p = s; *p; p++)
        if (*p == '/' || (unsigned char)*p < 0x20 || *p == 0x7f)
            return 0;
    return 1;
}

/* A Camera's ImageResolution: two whole numbers 1..CAMERA_MAX_SIDE, at most
 * CAMERA_MAX_PIXELS together. */
static int s_camera_resolution(struct s_parse *P, const xmlNode *res, const char *owner, long wh[2])
{
    char *txt = s_text(res);
    struct s_tok t = {txt ? txt : "", s_text_line(res), 0};
    const char *s;
    size_t len;
    int k = 0, rc = 0;
    char what[96];
    snprintf(what, sizeof what, "ImageResolution of %s", owner);
    while (!rc && s_tok_next(&t, &s, &len)) {
        if (k == 2)
            rc = s_err(P, t.line, "%s has more than 2 numbers", what);
        else if (s_tok_long(P, &t, s, len, what, 1, CAMERA_MAX_SIDE, &wh[k]))
            rc = -1;
        else
            k++;
    }
    if (!rc && k < 2)
        rc = s_err(P, s_line(res), "%s needs 2 numbers (width height), found %d", what, k);
    free(txt);
    if (rc)
        return -1;
    if ((long long)wh[0] * wh[1] > CAMERA_MAX_PIXELS)
        return diag_set_at(P->d, DIAG_ELIMIT, P->name, s_pos_line(s_line(res)),
                           s_pos_col(s_line(res)),
                           "ImageResolution of %s is %ldx%ld, more than %lld pixels", owner, wh[0],
                           wh[1], CAMERA_MAX_PIXELS);
    return 0;
}

/* A Camera's ImageName, trimmed, into name[CAMERA_NAME_MAX]. */
static int s_camera_name(struct s_parse *P, const xmlNode *in, const char *owner, char *name)
{
    char *raw = s_text(in);
    const char *a = raw ? raw : "";
    while (*a && isspace((unsigned char)*a))
        a++;
    size_t l = strlen(a);
    while (l && isspace((unsigned char)a[l - 1]))
        l--;
    int rc = 0;
    if (l >= CAMERA_NAME_MAX) {
        rc = s_err(P, s_line(in), "ImageName of %s is too long", owner);
    } else {
        memcpy(name, a, l);
        name[l] = '\0';
    }
    free(raw);
    return rc ? -1 : 0;
}

static int s_read_camera(struct s_parse *P, const xmlNode *n)
{
    int id;
    if (s_id(P, n, "Camera", &id))
        return -1;
    char owner[48];
    snprintf(owner, sizeof owner, "Camera %d", id);
    char *type = s_attr(n, "type");
    int lookat = 0;
    if (type) {
        lookat = !strcmp(type, "lookAt");
        int ok = lookat || !strcmp(type, "simple") || !*type;
        if (!ok)
            s_err(P, s_line(n), "%s has unknown type '%.40s' (lookAt or none)", owner, type);
        xmlFree(type);
        if (!ok)
            return -1;
    }
    float pos[3], up[3], g[3], dist, fovy = 0, np[5] = {0};
    if (s_req_floats(P, n, "Position", owner, pos, 3) ||
        s_req_floats(P, n, lookat ? "GazePoint" : "Gaze", owner, g, 3) ||
        s_req_floats(P, n, "Up", owner, up, 3) ||
        s_req_floats(P, n, "NearDistance", owner, &dist, 1))
        return -1;
    if (lookat) {
        if (s_req_floats(P, n, "FovY", owner, &fovy, 1))
            return -1;
        if (!(fovy > 0.0f && fovy < 180.0f))
            return s_err(P, s_line(s_child(n, "FovY")),
                         "FovY of %s must be between 0 and 180 degrees", owner);
    } else {
        const xmlNode *c = s_child(n, "NearPlane");
        if (!c)
            return s_err(P, s_line(n), "%s has no NearPlane", owner);
        char what[96];
        snprintf(what, sizeof what, "NearPlane of %s", owner);
        /* §5: a 5th value (equal to NearDistance) appears in two files; ignored */
        if (s_floats_of(P, c, what, np, 4, 5) < 0)
            return -1;
        if (!(np[1] != np[0]) || !(np[3] != np[2]))
            return s_err(P, s_line(c), "NearPlane of %s has zero width or height", owner);
    }
    if (!(dist > 0.0f))
        return s_err(P, s_line(s_child(n, "NearDistance")), "NearDistance of %s must be positive",
                     owner);
    const xmlNode *res = s_child(n, "ImageResolution");
    if (!res)
        return s_err(P, s_line(n), "%s has no ImageResolution", owner);
    long wh[2];
    if (s_camera_resolution(P, res, owner, wh))
        return -1;
    const xmlNode *in = s_child(n, "ImageName");
    if (!in)
        return s_err(P, s_line(n), "%s has no ImageName", owner);
    char name[CAMERA_NAME_MAX];
    if (s_camera_name(P, in, owner, name))
        return -1;
    if (!s_valid_image_name(name))
        return s_err(P, s_line(in),
                     "ImageName '%s' of %s must be a plain file name (no '/', not '..')", name,
                     owner);
    for (int i = 0; i < P->s->ncameras; i++)
        if (!strcmp(P->s->cameras[i].image_name, name))
            return s_err(P, s_line(in), "ImageName '%s' of %s is also used by Camera %d", name,
                         owner, P->s->cameras[i].id);
    mat4 xf;
    if (s_transform_of(P, n, owner, &xf))
        return -1;
    struct camera cam;
    int rc = lookat ? camera_init_lookat(&cam, s_v3(pos), s_v3(g), s_v3(up), fovy, dist, (int)wh[0],
                                         (int)wh[1], xf)
                    : camera_init(&cam, s_v3(pos), s_v3(g), s_v3(up), np, dist, (int)wh[0],
                                  (int)wh[1], xf);
    if (rc)
        return s_err(P, s_line(n), "%s: %s and Up must be non-zero and not parallel", owner,
                     lookat ? "GazePoint - Position" : "Gaze");
    if (s_check_point(P, s_line(n), owner, cam.pos))
        return -1;
    cam.id = id;
    cam.line = s_pos_line(s_line(in));
    cam.col = s_pos_col(s_line(in));
    snprintf(cam.image_name, sizeof cam.image_name, "%s", name);
    scene_add_camera(P->s, &cam);
    return 0;
}

/* ---- extension: camera paths (docs/CAMERA-PATH.md) -------------------------- */

/* Catmull-Rom through p1 (t = 0) and p2 (t = 1); p0 and p3 shape the tangents.
 * At t = 0 the result is exactly p1, so key frames land on their key. */
static vec3 s_catmull_rom(vec3 p0, vec3 p1, vec3 p2, vec3 p3, double t)
{
    double t2 = t * t, t3 = t2 * t;
    double a = -0.5 * t3 + t2 - 0.5 * t, b = 1.5 * t3 - 2.5 * t2 + 1.0,
           c = -1.5 * t3 + 2.0 * t2 + 0.5 * t, e = 0.5 * t3 - 0.5 * t2;
    return vec3_make((float)(a * p0.x + b * p1.x + c * p2.x + e * p3.x),
                     (float)(a * p0.y + b * p1.y + c * p2.y + e * p3.y),
                     (float)(a * p0.z + b * p1.z + c * p2.z + e * p3.z));
}

static vec3 s_lerp(vec3 a, vec3 b, double t)
{
    return vec3_make((float)(a.x + (b.x - a.x) * t), (float)(a.y + (b.y - a.y) * t),
                     (float)(a.z + (b.z - a.z) * t));
}

struct s_key {
    long frame;
    vec3 v[3]; /* Position, GazePoint, Up */
};

/* A printf pattern with exactly one %d conversion (optionally %0Nd / %Nd, N
 * at most 9), and %% for a literal percent sign. */
static int s_frame_pattern_ok(const char *p)
{
    int conv = 0;
    for (; *p; p++) {
        if (*p != '%')
            continue;
        p++;
        if (*p == '%')
            continue;
        if (*p == '0')
            p++;
        if (*p >= '1' && *p <= '9')
            p++;
        if (*p != 'd')
            return 0;
        conv++;
    }
    return conv == 1;
}

/* What a CameraPath says of every frame: how many, how they are interpolated,
 * the lens, the size, the name pattern and the transform. */
struct s_path {
    int id;
    char owner[48];
    long frames;
    int catmull;
    int have_fov;
    float dist, fovy, np[5];
    long W, H;
    char pattern[CAMERA_NAME_MAX];
    long name_line;
    mat4 xf;
};

/* frames= and interpolation= of a CameraPath. */
static int s_path_attrs(struct s_parse *P, const xmlNode *n, struct s_path *pa)
{
    char *fa = s_attr(n, "frames");
    if (!fa)
        return s_err(P, s_line(n), "%s has no frames attribute", pa->owner);
    struct s_tok t = {fa, s_line(n), S_TOK_FIXED};
    const char *s;
    size_t len;
    int bad = !s_tok_next(&t, &s, &len) ||
              s_tok_long(P, &t, s, len, "frames", 1, SCENE_FILE_MAX_PATH_FRAMES, &pa->frames);
    xmlFree(fa);
    if (bad)
        return P->d->code ? -1 : s_err(P, s_line(n), "%s has an empty frames attribute", pa->owner);
    pa->catmull = 1;
    char *ia = s_attr(n, "interpolation");
    if (ia) {
        int ok = !strcmp(ia, "catmull-rom") || !strcmp(ia, "linear");
        pa->catmull = !strcmp(ia, "catmull-rom");
        if (!ok)
            s_err(P, s_line(n), "%s has unknown interpolation '%.40s' (catmull-rom or linear)",
                  pa->owner, ia);
        xmlFree(ia);
        if (!ok)
            return -1;
    }
    return 0;
}

/* The lens (FovY, look-at style, or a NearPlane), the resolution, the ImageName
 * pattern and the transform of a CameraPath. */
static int s_path_lens(struct s_parse *P, const xmlNode *n, struct s_path *pa)
{
    const char *owner = pa->owner;
    pa->have_fov = s_child(n, "FovY") != NULL;
    if (s_req_floats(P, n, "NearDistance", owner, &pa->dist, 1))
        return -1;
    if (!(pa->dist > 0.0f))
        return s_err(P, s_line(n), "NearDistance of %s must be positive", owner);
    if (pa->have_fov) {
        if (s_req_floats(P, n, "FovY", owner, &pa->fovy, 1))
            return -1;
        if (!(pa->fovy > 0.0f && pa->fovy < 180.0f))
            return s_err(P, s_line(s_child(n, "FovY")),
                         "FovY of %s must be between 0 and 180 degrees", owner);
    } else {
        const xmlNode *c = s_child(n, "NearPlane");
        if (!c)
            return s_err(P, s_line(n), "%s has neither FovY nor NearPlane", owner);
        char what[96];
        snprintf(what, sizeof what, "NearPlane of %s", owner);
        if (s_floats_of(P, c, what, pa->np, 4, 5) < 0)
            return -1;
    }
    const xmlNode *res = s_child(n, "ImageResolution");
    float whf[2];
    if (!res)
        return s_err(P, s_line(n), "%s has no ImageResolution", owner);
    if (s_req_floats(P, n, "ImageResolution", owner, whf, 2))
        return -1;
    pa->W = (long)whf[0], pa->H = (long)whf[1];
    if ((float)pa->W != whf[0] || (float)pa->H != whf[1] || pa->W < 1 || pa->H < 1 ||
        pa->W > CAMERA_MAX_SIDE || pa->H > CAMERA_MAX_SIDE ||
        (long long)pa->W * pa->H > CAMERA_MAX_PIXELS)
        return s_err(P, s_line(res), "ImageResolution of %s must be two whole numbers 1..%d", owner,
                     CAMERA_MAX_SIDE);
    const xmlNode *in = s_child(n, "ImageName");
    if (!in)
        return s_err(P, s_line(n), "%s has no ImageName", owner);
    pa->name_line = s_line(in);
    char *raw = s_text(in);
    const char *a = raw;
    while (*a && isspace((unsigned char)*a))
        a++;
    size_t l = strlen(a);
    while (l && isspace((unsigned char)a[l - 1]))
        l--;
    snprintf(pa->pattern, sizeof pa->pattern, "%.*s", (int)(l < sizeof pa->pattern - 16 ? l : 0),
             a);
    free(raw);
    if (!s_frame_pattern_ok(pa->pattern))
        return s_err(P, pa->name_line,
                     "ImageName of %s must hold exactly one frame number conversion such as %%d "
                     "or %%04d",
                     owner);
    return s_transform_of(P, n, owner, &pa->xf) ? -1 : 0;
}

/* The Keys of a CameraPath, in increasing frame order (*keys the caller frees). */
static int s_path_keys(struct s_parse *P, const xmlNode *n, const struct s_path *pa,
                       struct s_key **keys, int *nkeys)
{
    const char *owner = pa->owner;
    int rc = 0;
    *keys = NULL;
    *nkeys = 0;
    for (const xmlNode *k = n->children; k && !rc; k = k->next) {
        if (!s_is(k, "Key"))
            continue;
        struct s_key key;
        char *fr = s_attr(k, "frame");
        if (!fr)
            return s_err(P, s_line(k), "a Key of %s has no frame attribute", owner);
        struct s_tok t = {fr, s_line(k), S_TOK_FIXED};
        const char *ts;
        size_t tl;
        int bad = !s_tok_next(&t, &ts, &tl) ||
                  s_tok_long(P, &t, ts, tl, "frame of a Key", 0, pa->frames - 1, &key.frame);
        xmlFree(fr);
        if (bad)
            return P->d->code ? -1 : s_err(P, s_line(k), "a Key of %s has an empty frame", owner);
        if (*nkeys && key.frame <= (*keys)[*nkeys - 1].frame)
            return s_err(P, s_line(k), "Key frames of %s must increase (%ld after %ld)", owner,
                         key.frame, (*keys)[*nkeys - 1].frame);
        char kowner[80];
        snprintf(kowner, sizeof kowner, "the Key at frame %ld of %s", key.frame, owner);
        float f[3];
        static const char *const names[3] = {"Position", "GazePoint", "Up"};
        for (int c = 0; c < 3 && !rc; c++) {
            if (s_req_floats(P, k, names[c], kowner, f, 3))
                rc = -1;
            else
                key.v[c] = s_v3(f);
        }
        if (rc)
            return -1;
        *keys = xreallocarray(*keys, (size_t)*nkeys + 1, sizeof **keys);
        (*keys)[(*nkeys)++] = key;
    }
    return *nkeys == 0 ? s_err(P, s_line(n), "%s has no Key", owner) : 0;
}

/* Frame fr's camera: its keys' position, gaze point and up, interpolated. */
static int s_path_frame(struct s_parse *P, const xmlNode *n, const struct s_path *pa,
                        const struct s_key *keys, int nkeys, long fr)
{
    /* the segment holding this frame, and where in it */
    int i = 0;
    while (i + 1 < nkeys && keys[i + 1].frame <= fr)
        i++;
    vec3 v[3];
    if (i + 1 >= nkeys || fr <= keys[i].frame) {
        for (int c = 0; c < 3; c++)
            v[c] = keys[i].v[c];
    } else {
        double t = (double)(fr - keys[i].frame) / (double)(keys[i + 1].frame - keys[i].frame);
        const struct s_key *k0 = &keys[i > 0 ? i - 1 : i], *k1 = &keys[i], *k2 = &keys[i + 1],
                           *k3 = &keys[i + 2 < nkeys ? i + 2 : i + 1];
        for (int c = 0; c < 3; c++)
            v[c] = pa->catmull ? s_catmull_rom(k0->v[c], k1->v[c], k2->v[c], k3->v[c], t)
                               : s_lerp(k1->v[c], k2->v[c], t);
    }
    struct camera cam;
    int bad = pa->have_fov ? camera_init_lookat(&cam, v[0], v[1], v[2], pa->fovy, pa->dist,
                                                (int)pa->W, (int)pa->H, pa->xf)
                           : camera_init(&cam, v[0], vec3_sub(v[1], v[0]), v[2], pa->np, pa->dist,
                                         (int)pa->W, (int)pa->H, pa->xf);
    if (bad)
        return s_err(P, s_line(n), "%s: at frame %ld the gaze is zero or parallel to Up", pa->owner,
                     fr);
    cam.id = pa->id;
    cam.line = s_pos_line(pa->name_line);
    cam.col = s_pos_col(pa->name_line);
    /* the pattern was checked to hold exactly one %d */
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wformat-nonliteral"
    snprintf(cam.image_name, sizeof cam.image_name, pa->pattern, (int)fr);
#pragma GCC diagnostic pop
    if (!s_valid_image_name(cam.image_name))
        return s_err(P, pa->name_line, "ImageName '%s' of %s must be a plain file name",
                     cam.image_name, pa->owner);
    if (s_check_point(P, s_line(n), pa->owner, cam.pos))
        return -1;
    scene_add_camera(P->s, &cam);
    return 0;
}

static int s_read_camera_path(struct s_parse *P, const xmlNode *n)
{
    struct s_path pa;
    memset(&pa, 0, sizeof pa);
    if (s_id(P, n, "CameraPath", &pa.id))
        return -1;
    snprintf(pa.owner, sizeof pa.owner, "CameraPath %d", pa.id);
    if (s_path_attrs(P, n, &pa) || s_path_lens(P, n, &pa))
        return -1;
    struct s_key *keys = NULL;
    int nkeys = 0;
    int rc = s_path_keys(P, n, &pa, &keys, &nkeys);
    for (long fr = 0; fr < pa.frames && !rc; fr++)
        rc = s_path_frame(P, n, &pa, keys, nkeys, fr);
    free(keys);
    return rc ? -1 : 0;
}

/* ---- §6 lights -------------------------------------------------------------------- */

static int s_read_lights(struct s_parse *P, const xmlNode *block)
{
    for (const xmlNode *c = block->children; c; c = c->next) {
        if (s_is(c, "AmbientLight")) {
            float f[3];
            if (s_floats_of(P, c, "AmbientLight", f, 3, 3) < 0)
                return -1;
            if (f[0] < 0 || f[1] < 0 || f[2] < 0)
                return s_err(P, s_line(c), "AmbientLight is negative");
            P->s->ambient = s_v3(f);
        } else if (s_is(c, "PointLight")) {
            struct scene_light l;
            if (s_id(P, c, "PointLight", &l.id))
                return -1;
            char owner[48];
            snprintf(owner, sizeof owner, "PointLight %d", l.id);
            float pos[3], in[3];
            if (s_req_floats(P, c, "Position", owner, pos, 3) ||
                s_req_floats(P, c, "Intensity", owner, in, 3))
                return -1;
            if (in[0] < 0 || in[1] < 0 || in[2] < 0)
                return s_err(P, s_line(s_child(c, "Intensity")), "Intensity of %s is negative",
                             owner);
            mat4 xf;
            if (s_transform_of(P, c, owner, &xf))
                return -1;
            l.pos = xform_point(xf, s_v3(pos));
            l.intensity = s_v3(in);
            if (s_check_point(P, s_line(c), owner, l.pos))
                return -1;
            scene_add_light(P->s, &l);
        }
    }
    return 0;
}

/* ---- §10 objects ---------------------------------------------------------------------- */

static int s_check_invertible(struct s_parse *P, const xmlNode *n, const char *owner, mat4 m)
{
    mat4 inv;
    if (xform_invert(m, &inv) != 0)
        return s_err(P, s_line(n), "%s has a singular transformation (a scaling by zero?)", owner);
    return 0;
}

/* Reads the vertex ids of inline <Faces> (or Indices) into a compact mesh. */
static struct mesh *s_inline_faces(struct s_parse *P, const xmlNode *faces, const char *owner,
                                   long offset)
{
    char *txt = s_text(faces);
    struct s_tok t = {txt ? txt : "", s_text_line(faces), 0};
    const char *s;
    size_t len;
    uint32_t *idx = NULL;
    size_t n = 0, cap = 0;
    char what[96];
    snprintf(what, sizeof what, "Faces of %s", owner);
    int rc = 0;
    long last_line = t.line;
    while (s_tok_next(&t, &s, &len)) {
        long id;
        uint32_t vi = 0;
        last_line = t.line;
        if (n / 3 >= SCENE_FILE_MAX_ITEMS) {
            rc = diag_set_at(P->d, DIAG_ELIMIT, P->name, s_pos_line(t.line), s_pos_col(t.line),
                             "%s has more than %u faces", what, SCENE_FILE_MAX_ITEMS);
            break;
        }
        if (s_tok_long(P, &t, s, len, what, LONG_MIN / 2, LONG_MAX / 2, &id) ||
            s_vertex_ref(P, id + offset, t.line, what, &vi)) {
            rc = -1;
            break;
        }
        if (n == cap) {
            cap = cap ? 2 * cap : 96;
            idx = xreallocarray(idx, cap, sizeof *idx);
        }
        idx[n++] = vi;
    }
    if (!rc && n % 3)
        rc = s_err(P, last_line, "%s has %zu vertex ids, not a multiple of 3", what, n);
    if (txt)
        free(txt);
    if (rc) {
        free(idx);
        return NULL;
    }
    /* compact: only the vertices this mesh uses, shared by index (smooth normals) */
    if (!P->remap) {
        P->remap = xmallocarray(P->nverts ? P->nverts : 1, sizeof *P->remap);
        for (uint32_t i = 0; i < P->nverts; i++)
            P->remap[i] = -1;
    }
    uint32_t nv = 0;
    for (size_t i = 0; i < n; i++)
        if (P->remap[idx[i]] < 0)
            P->remap[idx[i]] = (int32_t)nv++;
    struct mesh *m = mesh_new(nv, (uint32_t)(n / 3));
    for (size_t i = 0; i < n; i++) {
        uint32_t local = (uint32_t)P->remap[idx[i]];
        m->pos[local] = P->verts[idx[i]];
        m->tris[i] = local;
    }
    for (size_t i = 0; i < n; i++)
        P->remap[idx[i]] = -1;
    free(idx);
    return m;
}

static int s_add_base(struct s_parse *P, const struct s_base *b)
{
    int at = s_idmap_get(&P->base_ids, b->id);
    int n = P->nbases;
    if ((n & (n - 1)) == 0)
        P->bases = xreallocarray(P->bases, n ? 2 * (size_t)n : 8, sizeof *P->bases);
    P->bases[n] = *b;
    P->nbases++;
    /* §2: ids may repeat; only a baseMeshId that hits a repeated id is an error */
    s_idmap_put(&P->base_ids, b->id, at == -1 ? n : -2);
    return n;
}

static int s_read_mesh(struct s_parse *P, const xmlNode *n)
{
    int id;
    if (s_id(P, n, "Mesh", &id))
        return -1;
    char owner[48];
    snprintf(owner, sizeof owner, "Mesh %d", id);
    int mat = s_material_of(P, n, owner, 1);
    if (mat < 0)
        return -1;
    int smooth = 0;
    char *sm = s_attr(n, "shadingMode");
    if (sm) {
        smooth = !strcmp(sm, "smooth");
        int ok = smooth || !strcmp(sm, "flat");
        if (!ok)
            s_err(P, s_line(n), "%s has unknown shadingMode '%.40s' (smooth or flat)", owner, sm);
        xmlFree(sm);
        if (!ok)
            return -1;
    }
    mat4 xf;
    if (s_transform_of(P, n, owner, &xf) || s_check_invertible(P, n, owner, xf))
        return -1;
    const xmlNode *faces = s_child(n, "Faces");
    if (!faces)
        return s_err(P, s_line(n), "%s has no Faces", owner);
    char *ply = s_attr(faces, "plyFile");
    struct mesh *m = NULL;
    if (ply) {
        char *txt = s_text(faces);
        int has_text = 0;
        for (const char *p = txt ? txt : ""; *p; p++)
            has_text |= !isspace((unsigned char)*p);
        if (txt)
            free(txt);
        if (has_text) {
            xmlFree(ply);
            return s_err(P, s_line(faces), "Faces of %s has both a plyFile and inline indices",
                         owner);
        }
        if (!*ply) {
            xmlFree(ply);
            return s_err(P, s_line(faces), "Faces of %s has an empty plyFile", owner);
        }
        struct diag pd;
        diag_clear(&pd);
        m = P->ply ? P->ply(P->ply_ctx, ply, &pd) : NULL;
        if (!m) {
            if (!P->ply)
                diag_set(&pd, DIAG_EINPUT, NULL, 0, "no PLY loader for '%s'", ply);
            char msg[DIAG_FILE_MAX + DIAG_MSG_MAX + 32];
            diag_format(&pd, msg, sizeof msg);
            if (pd.code == DIAG_ENOENT || !pd.file[0])
                diag_set_at(P->d, pd.code, P->name, s_pos_line(s_line(faces)),
                            s_pos_col(s_line(faces)), "%s (plyFile of %s)", msg, owner);
            else
                diag_set(P->d, pd.code, pd.file, pd.line, "%s (plyFile of %s at %s:%d)", pd.msg,
                         owner, P->name, s_pos_line(s_line(faces)));
            xmlFree(ply);
            return -1;
        }
        xmlFree(ply);
    } else {
        long offset = 0;
        char *vo = s_attr(faces, "vertexOffset");
        if (vo) {
            struct s_tok t = {vo, s_line(faces), S_TOK_FIXED};
            const char *s;
            size_t len;
            int bad = !s_tok_next(&t, &s, &len) ||
                      s_tok_long(P, &t, s, len, "vertexOffset", -(1L << 30), 1L << 30, &offset);
            xmlFree(vo);
            if (bad)
                return P->d->code ? -1 : s_err(P, s_line(faces), "empty vertexOffset");
        }
        m = s_inline_faces(P, faces, owner, offset);
        if (!m)
            return -1;
    }
    int mi = scene_add_mesh(P->s, m);
    aabb mb = s_mesh_bounds(m);
    if (s_check_range(P, s_line(n), owner, xform_identity(), mb) ||
        s_check_range(P, s_line(n), owner, xf, mb))
        return -1;
    struct s_base b;
    memset(&b, 0, sizeof b);
    b.id = id;
    b.line = s_line(n);
    b.mesh = mi;
    b.material = mat;
    b.smooth = smooth;
    b.local = xf;
    s_add_base(P, &b);
    return 0;
}

static int s_read_instance(struct s_parse *P, const xmlNode *n)
{
    int id;
    if (s_id(P, n, "MeshInstance", &id))
        return -1;
    char owner[48];
    snprintf(owner, sizeof owner, "MeshInstance %d", id);
    struct s_base b;
    memset(&b, 0, sizeof b);
    b.id = id;
    b.line = s_line(n);
    b.is_instance = 1;
    char *base = s_attr(n, "baseMeshId");
    if (!base)
        return s_err(P, s_line(n), "%s has no baseMeshId", owner);
    {
        struct s_tok t = {base, s_line(n), S_TOK_FIXED};
        const char *s;
        size_t len;
        long v = 0;
        int bad = !s_tok_next(&t, &s, &len) ||
                  s_tok_long(P, &t, s, len, "baseMeshId", INT_MIN, INT_MAX, &v);
        xmlFree(base);
        if (bad)
            return P->d->code ? -1 : s_err(P, s_line(n), "%s has an empty baseMeshId", owner);
        b.base_id = (int)v;
    }
    char *reset = s_attr(n, "resetTransform");
    if (reset) {
        int ok = !strcmp(reset, "true") || !strcmp(reset, "false");
        b.reset = !strcmp(reset, "true");
        if (!ok)
            s_err(P, s_line(n), "resetTransform of %s must be true or false, not '%.40s'", owner,
                  reset);
        xmlFree(reset);
        if (!ok)
            return -1;
    }
    b.material = s_material_of(P, n, owner, 0);
    if (b.material == -1)
        return -1;
    if (b.material == -2)
        b.material = -1;
    if (s_transform_of(P, n, owner, &b.local))
        return -1;
    s_add_base(P, &b);
    return 0;
}

/* Resolves the baseMeshId chain of bases[i]: world transform, root mesh,
 * material (§10). Iterative: a chain may be as long as the file, far deeper
 * than a recursive walk's stack allows. */
static int s_resolve(struct s_parse *P, int i)
{
    if (P->bases[i].state == 2)
        return 0;
    /* walk down to a resolved base or a Mesh, marking the path */
    int *path = xmallocarray((size_t)P->nbases + 1, sizeof *path);
    int np = 0, j = i, rc = 0;
    for (;;) {
        struct s_base *b = &P->bases[j];
        if (b->state == 2)
            break;
        if (b->state == 1) {
            rc = s_err(P, b->line, "MeshInstance %d: baseMeshId chain loops back to itself", b->id);
            goto out;
        }
        if (!b->is_instance) {
            b->root_mesh = b->mesh;
            b->eff_material = b->material;
            b->eff_smooth = b->smooth;
            b->world = b->local;
            b->state = 2;
            break;
        }
        b->state = 1;
        path[np++] = j;
        int k = s_idmap_get(&P->base_ids, b->base_id);
        if (k == -1) {
            rc = s_err(P, b->line, "Mesh %d referenced by MeshInstance %d is not defined",
                       b->base_id, b->id);
            goto out;
        }
        if (k == -2) {
            rc = s_err(P, b->line,
                       "baseMeshId %d of MeshInstance %d is ambiguous: several Mesh/MeshInstance "
                       "elements have that id",
                       b->base_id, b->id);
            goto out;
        }
        j = k;
    }
    /* unwind: each instance on the path from its (now resolved) base */
    while (np > 0) {
        struct s_base *b = &P->bases[path[--np]];
        const struct s_base *base = &P->bases[j];
        b->root_mesh = base->root_mesh;
        b->eff_material = b->material >= 0 ? b->material : base->eff_material;
        b->eff_smooth = base->eff_smooth;
        /* resetTransform=true: only the instance's own transform, applied to the
         * base's untransformed geometry; else T * M_base */
        b->world = b->reset ? b->local : xform_mul(b->local, base->world);
        b->state = 2;
        j = (int)(b - P->bases);
    }
out:
    free(path);
    return rc;
}

static int s_read_objects(struct s_parse *P, const xmlNode *block)
{
    for (const xmlNode *c = block->children; c; c = c->next) {
        if (c->type != XML_ELEMENT_NODE)
            continue;
        if (s_is(c, "Mesh")) {
            if (s_read_mesh(P, c))
                return -1;
        } else if (s_is(c, "MeshInstance")) {
            if (s_read_instance(P, c))
                return -1;
        } else if (s_is(c, "Triangle") || s_is(c, "Sphere") || s_is(c, "Plane")) {
            const char *kind = (const char *)c->name;
            struct scene_object o;
            memset(&o, 0, sizeof o);
            if (s_id(P, c, kind, &o.id))
                return -1;
            char owner[48];
            snprintf(owner, sizeof owner, "%s %d", kind, o.id);
            if ((o.material = s_material_of(P, c, owner, 1)) < 0 ||
                s_transform_of(P, c, owner, &o.world_from_object) ||
                s_check_invertible(P, c, owner, o.world_from_object))
                return -1;
            if (s_is(c, "Triangle")) {
                o.shape = SCENE_TRIANGLE;
                const xmlNode *ind = s_child(c, "Indices");
                if (!ind)
                    return s_err(P, s_line(c), "%s has no Indices", owner);
                char *txt = s_text(ind);
                struct s_tok t = {txt ? txt : "", s_text_line(ind), 0};
                const char *s;
                size_t len;
                int k = 0, rc = 0;
                char what[96];
                snprintf(what, sizeof what, "Indices of %s", owner);
                while (!rc && s_tok_next(&t, &s, &len)) {
                    long id;
                    uint32_t vi = 0;
                    if (k == 3)
                        rc = s_err(P, t.line, "%s has more than 3 vertex ids", what);
                    else if (s_tok_long(P, &t, s, len, what, LONG_MIN, LONG_MAX, &id) ||
                             s_vertex_ref(P, id, t.line, what, &vi))
                        rc = -1;
                    else
                        o.p[k++] = P->verts[vi];
                }
                if (txt)
                    free(txt);
                if (!rc && k < 3)
                    rc = s_err(P, s_line(ind), "%s needs 3 vertex ids, found %d", what, k);
                if (rc)
                    return -1;
            } else if (s_is(c, "Sphere")) {
                o.shape = SCENE_SPHERE;
                if (s_single_vertex(P, c, "Center", owner, &o.p[0]) ||
                    s_req_floats(P, c, "Radius", owner, &o.radius, 1))
                    return -1;
                if (!(o.radius > 0.0f))
                    return s_err(P, s_line(s_child(c, "Radius")), "Radius of %s must be positive",
                                 owner);
            } else {
                o.shape = SCENE_PLANE;
                float nrm[3];
                if (s_single_vertex(P, c, "Point", owner, &o.p[0]) ||
                    s_req_floats(P, c, "Normal", owner, nrm, 3))
                    return -1;
                o.normal = s_v3(nrm);
                if (!(vec3_length(o.normal) > 0.0f))
                    return s_err(P, s_line(s_child(c, "Normal")), "Normal of %s is zero", owner);
            }
            aabb ob = aabb_empty();
            if (o.shape == SCENE_TRIANGLE)
                for (int k = 0; k < 3; k++)
                    ob = aabb_extend(ob, o.p[k]);
            else if (o.shape == SCENE_SPHERE) {
                if (!(o.radius <= SCENE_FILE_MAX_COORD))
                    return s_err(P, s_line(s_child(c, "Radius")),
                                 "Radius of %s is beyond the supported range (%g)", owner,
                                 SCENE_FILE_MAX_COORD);
                vec3 rr = vec3_make(o.radius, o.radius, o.radius);
                ob.lo = vec3_sub(o.p[0], rr);
                ob.hi = vec3_add(o.p[0], rr);
            } else
                ob = aabb_extend(ob, o.p[0]);
            if (s_check_range(P, s_line(c), owner, o.world_from_object, ob))
                return -1;
            scene_add_object(P->s, &o);
        }
    }
    return 0;
}

/* ---- document ------------------------------------------------------------------- */

static pthread_once_t s_xml_once = PTHREAD_ONCE_INIT;
static void s_xml_init(void) { xmlInitParser(); }

/* Keeps the first error libxml2 reports: later ones are mostly consequences
 * ("Premature end of data" at the end of the file after an unclosed tag). */
struct s_xml_err {
    int have;
    int line;
    char msg[DIAG_MSG_MAX];
};

static void s_xml_error(void *ctx, xmlErrorPtr e)
{
    struct s_xml_err *x = ctx;
    if (x->have || !e || e->level < XML_ERR_ERROR)
        return;
    x->have = 1;
    x->line = e->line;
    snprintf(x->msg, sizeof x->msg, "%s", e->message ? e->message : "not well-formed XML");
    size_t l = strlen(x->msg);
    while (l && (x->msg[l - 1] == '\n' || x->msg[l - 1] == ' '))
        x->msg[--l] = '\0';
}

/* A UTF-16 text (by its byte order mark or by a NUL beside the first character)
 * whose first character is '{': JSON saved as UTF-16. */
static int s_utf16_json(const char *t, size_t len)
{
    const unsigned char *u = (const unsigned char *)t;
    if (len >= 4 && ((u[0] == 0xFF && u[1] == 0xFE) || (u[0] == 0xFE && u[1] == 0xFF)))
        u += 2, len -= 2;
    return len >= 2 && ((u[0] == '{' && u[1] == 0) || (u[0] == 0 && u[1] == '{'));
}

/* The element tree of a scene file in either form, told apart by content: XML
 * starts with '<' (after a byte order mark and white space), JSON as JSON does. */
static xmlDoc *s_read_doc(const char *xml, size_t len, const char *name, struct diag *d)
{
    pthread_once(&s_xml_once, s_xml_init);
    if (len > (size_t)INT_MAX)
        return diag_set(d, DIAG_ELIMIT, name, 0, "scene file is larger than 2 GiB"), NULL;
    if (s_utf16_json(xml, len))
        return diag_set(d, DIAG_EINPUT, name, 1, "JSON scene files must be UTF-8, not UTF-16"),
               NULL;
    if (scene_json_sniff(xml, len))
        return scene_json_read(xml, len, name, d);
    if (scene_json_lead(xml, len) == len)
        return diag_set(d, DIAG_EINPUT, name, 0, "the scene file is empty"), NULL;
    xmlParserCtxt *ctx = xmlNewParserCtxt();
    if (!ctx)
        return diag_set(d, DIAG_EINTERNAL, name, 0, "cannot create an XML parser"), NULL;
    /* the structured handler is per thread in libxml2; restored afterwards */
    struct s_xml_err first = {0, 0, ""};
    xmlStructuredErrorFunc old_fn = xmlStructuredError;
    void *old_ctx = xmlStructuredErrorContext;
    xmlSetStructuredErrorFunc(&first, s_xml_error);
    xmlDoc *doc = xmlCtxtReadMemory(ctx, xml, (int)len, name, NULL,
                                    XML_PARSE_NONET | XML_PARSE_NOWARNING | XML_PARSE_BIG_LINES |
                                        XML_PARSE_HUGE);
    xmlSetStructuredErrorFunc(old_ctx, old_fn);
    if (!doc || !ctx->wellFormed) {
        if (!first.have) {
            const xmlError *e = xmlCtxtGetLastError(ctx);
            first.line = e ? e->line : 0;
            snprintf(first.msg, sizeof first.msg, "%s",
                     e && e->message ? e->message : "not well-formed XML");
        }
        diag_set(d, DIAG_EINPUT, name, first.line, "malformed XML: %s", first.msg);
        if (doc)
            xmlFreeDoc(doc);
        xmlFreeParserCtxt(ctx);
        return NULL;
    }
    xmlFreeParserCtxt(ctx);
    if (doc->intSubset || doc->extSubset) {
        /* the line of the declaration: libxml2 keeps none for DTD nodes */
        long line = 1;
        const char *at = NULL;
        for (size_t i = 0; i + 9 <= len; i++)
            if (!memcmp(xml + i, "<!DOCTYPE", 9)) {
                at = xml + i;
                break;
            }
        for (const char *q = xml; at && q < at; q++)
            line += *q == '\n';
        xmlFreeDoc(doc);
        diag_set(d, DIAG_EINPUT, name, (int)line,
                 "DOCTYPE declarations are not allowed in scene files (no entities, no DTD)");
        return NULL;
    }
    return doc;
}

/* The two attributes the course's JSON adds and its XML never has (docs/FORMAT.md
 * §1): type="xyz" on VertexData, type="triangle" on inline Faces. */
static void s_drop_json_defaults(xmlNode *n)
{
    for (xmlNode *c = n->children; c; c = c->next) {
        if (c->type != XML_ELEMENT_NODE)
            continue;
        xmlAttr *t = xmlHasProp(c, (const xmlChar *)"type");
        xmlChar *v = t ? xmlNodeGetContent((xmlNode *)t) : NULL;
        if (v && ((s_is(c, "VertexData") && xmlStrEqual(v, (const xmlChar *)"xyz")) ||
                  (s_is(c, "Faces") && xmlStrEqual(v, (const xmlChar *)"triangle") &&
                   !xmlHasProp(c, (const xmlChar *)"plyFile"))))
            xmlRemoveProp(t);
        xmlFree(v);
        s_drop_json_defaults(c);
    }
}

static int s_err_doc(struct diag *d, const char *name, const xmlNode *n, const char *msg)
{
    long pos = s_line(n);
    return diag_set_at(d, DIAG_EINPUT, name, s_pos_line(pos), s_pos_col(pos), "%s", msg);
}

/* 1 if s holds a character XML 1.0 cannot carry (a control character other than tab,
 * newline and carriage return). */
static int s_has_xml_illegal(const xmlChar *s)
{
    for (; s && *s; s++)
        if (*s < 0x20 && *s != '\t' && *s != '\n' && *s != '\r')
            return 1;
    return 0;
}

/* A tree from JSON can hold what XML cannot write: a key that is no element name
 * ("a b"), a control character in a value. Returns 0, or a DIAG code. */
static int s_check_xml_names(const xmlNode *n, const char *name, struct diag *d)
{
    char msg[DIAG_MSG_MAX];
    for (const xmlNode *c = n; c; c = c->next) {
        if (c->type == XML_TEXT_NODE && s_has_xml_illegal(c->content))
            return s_err_doc(d, name, c, "a value holds a control character XML cannot carry");
        if (c->type != XML_ELEMENT_NODE)
            continue;
        if (xmlValidateName(c->name, 0) != 0) {
            snprintf(msg, sizeof msg, "the key \"%.80s\" cannot be an XML element name",
                     (const char *)c->name);
            return s_err_doc(d, name, c, msg);
        }
        for (const xmlAttr *a = c->properties; a; a = a->next) {
            xmlChar *v = xmlNodeGetContent((const xmlNode *)a);
            int bad = xmlValidateName(a->name, 0) != 0, ctl = s_has_xml_illegal(v);
            xmlFree(v);
            if (bad || ctl) {
                snprintf(msg, sizeof msg, "the key \"_%.80s\" %s", (const char *)a->name,
                         bad ? "cannot be an XML attribute name"
                             : "holds a control character XML cannot carry");
                return s_err_doc(d, name, c, msg);
            }
        }
        if (s_check_xml_names(c->children, name, d))
            return d->code;
    }
    return 0;
}

static int s_cmp_cam_name(const void *a, const void *b)
{
    const struct camera *x = *(const struct camera *const *)a,
                        *y = *(const struct camera *const *)b;
    int c = strcmp(x->image_name, y->image_name);
    return c ? c : (x->line > y->line) - (x->line < y->line);
}

/* Two cameras (a CameraPath's frames included) writing one file: sorted, so
 * a path of 100,000 frames costs n log n, not n^2. */
static int s_duplicate_image_names(struct s_parse *P)
{
    int n = P->s->ncameras;
    if (n < 2)
        return 0;
    const struct camera **v = xmallocarray((size_t)n, sizeof *v);
    for (int i = 0; i < n; i++)
        v[i] = &P->s->cameras[i];
    qsort(v, (size_t)n, sizeof *v, s_cmp_cam_name);
    int rc = 0;
    for (int i = 1; i < n && !rc; i++)
        if (!strcmp(v[i - 1]->image_name, v[i]->image_name))
            rc = s_err(P, (long)v[i]->line * S_COLS + v[i]->col,
                       "ImageName '%s' is used by two cameras", v[i]->image_name);
    free(v);
    return rc;
}

static int s_parse_scene(struct s_parse *P, const xmlNode *root)
{
    struct scene *s = P->s;
    if (!root || !s_is(root, "Scene"))
        return s_err(P, root ? s_line(root) : 0, "the root element must be <Scene>");
    /* definitions first, wherever they are (§2) */
    for (const xmlNode *c = root->children; c; c = c->next) {
        if (s_is(c, "Transformations")) {
            if (s_read_transformations(P, c))
                return -1;
        } else if (s_is(c, "Materials")) {
            if (s_read_materials(P, c))
                return -1;
        } else if (s_is(c, "VertexData")) {
            if (s_read_vertex_data(P, c))
                return -1;
        }
    }
    for (const xmlNode *c = root->children; c; c = c->next) {
        float f[3];
        long v;
        if (s_is(c, "BackgroundColor")) {
            if (s_floats_of(P, c, "BackgroundColor", f, 3, 3) < 0)
                return -1;
            s->background = s_v3(f);
        } else if (s_is(c, "ShadowRayEpsilon")) {
            if (s_floats_of(P, c, "ShadowRayEpsilon", &s->shadow_eps, 1, 1) < 0)
                return -1;
            if (s->shadow_eps < 0.0f)
                return s_err(P, s_line(c), "ShadowRayEpsilon is negative");
        } else if (s_is(c, "IntersectionTestEpsilon")) {
            if (s_floats_of(P, c, "IntersectionTestEpsilon", &s->isect_eps, 1, 1) < 0)
                return -1;
        } else if (s_is(c, "MaxRecursionDepth")) {
            if (s_single_long(P, c, "MaxRecursionDepth", 0, SCENE_FILE_MAX_DEPTH, &v))
                return -1;
            s->max_depth = (int)v;
        } else if (s_is(c, "Cameras")) {
            for (const xmlNode *k = c->children; k; k = k->next)
                if ((s_is(k, "Camera") && s_read_camera(P, k)) ||
                    (s_is(k, "CameraPath") && s_read_camera_path(P, k)))
                    return -1;
        } else if (s_is(c, "Lights")) {
            if (s_read_lights(P, c))
                return -1;
        } else if (s_is(c, "Objects")) {
            if (s_read_objects(P, c))
                return -1;
        }
    }
    if (s->ncameras == 0)
        return s_err(P, s_line(root), "the scene has no Camera");
    if (s_duplicate_image_names(P))
        return -1;
    /* place every Mesh and MeshInstance (§10) */
    for (int i = 0; i < P->nbases; i++)
        if (s_resolve(P, i))
            return -1;
    for (int i = 0; i < P->nbases; i++) {
        const struct s_base *b = &P->bases[i];
        char owner[48];
        snprintf(owner, sizeof owner, "%s %d", b->is_instance ? "MeshInstance" : "Mesh", b->id);
        if (b->is_instance) {
            mat4 inv;
            if (xform_invert(b->world, &inv) != 0 || !xform_isfinite(b->world))
                return s_err(P, b->line, "%s has a singular transformation (a scaling by zero?)",
                             owner);
            if (s_check_range(P, b->line, owner, b->world, s_mesh_bounds(s->meshes[b->root_mesh])))
                return -1;
        }
        struct scene_object o;
        memset(&o, 0, sizeof o);
        o.shape = SCENE_MESH;
        o.id = b->id;
        o.material = b->eff_material;
        o.smooth = b->eff_smooth;
        o.mesh = b->root_mesh;
        o.world_from_object = b->world;
        scene_add_object(s, &o);
    }
    return 0;
}

static void s_parse_free(struct s_parse *P)
{
    for (int k = 0; k < S_XF_KINDS; k++) {
        free(P->xf[k]);
        hashmap_destroy(&P->xf_ids[k]);
    }
    hashmap_destroy(&P->mat_ids);
    hashmap_destroy(&P->base_ids);
    free(P->mat_lines);
    free(P->verts);
    free(P->bases);
    free(P->remap);
}

struct scene *scene_file_parse(const char *xml, size_t len, const char *name, scene_file_ply_fn ply,
                               void *ply_ctx, struct diag *d)
{
    xmlDoc *doc = s_read_doc(xml, len, name, d);
    if (!doc)
        return NULL;
    struct s_parse P;
    memset(&P, 0, sizeof P);
    P.name = name;
    P.d = d;
    P.s = scene_new();
    P.ply = ply;
    P.ply_ctx = ply_ctx;
    int rc = s_parse_scene(&P, xmlDocGetRootElement(doc));
    s_parse_free(&P);
    xmlFreeDoc(doc);
    if (rc) {
        if (d->code == DIAG_OK)
            diag_set(d, DIAG_EINPUT, name, 0, "invalid scene");
        scene_destroy(&P.s);
        return NULL;
    }
    return P.s;
}

/* ---- local files ---------------------------------------------------------------- */

struct s_dir_ctx {
    char dir[4096];
};

static struct mesh *s_ply_from_dir(void *ctx, const char *rel, struct diag *d)
{
    const struct s_dir_ctx *c = ctx;
    char path[8192];
    if (rel[0] == '/')
        snprintf(path, sizeof path, "%s", rel);
    else
        snprintf(path, sizeof path, "%s/%s", c->dir, rel);
    struct ply_mesh pm;
    if (ply_load_file(path, &pm, d) != 0)
        return NULL;
    return mesh_from_ply(&pm);
}

struct scene *scene_file_load(const char *path, struct diag *d)
{
    char *buf;
    size_t len;
    if (fileio_read_all(path, SCENE_FILE_MAX_BYTES, &buf, &len, d) != 0)
        return NULL;
    struct s_dir_ctx c;
    fileio_dirname(path, c.dir, sizeof c.dir);
    struct scene *s = scene_file_parse(buf, len, path, s_ply_from_dir, &c, d);
    free(buf);
    return s;
}

int scene_file_list_plys(const char *xml, size_t len, const char *name,
                         void (*fn)(void *ctx, const char *rel_path, int line), void *ctx,
                         struct diag *d)
{
    xmlDoc *doc = s_read_doc(xml, len, name, d);
    if (!doc)
        return d->code;
    const xmlNode *root = xmlDocGetRootElement(doc);
    for (const xmlNode *c = root ? root->children : NULL; c; c = c->next) {
        if (!s_is(c, "Objects"))
            continue;
        for (const xmlNode *o = c->children; o; o = o->next) {
            if (!s_is(o, "Mesh"))
                continue;
            const xmlNode *f = s_child(o, "Faces");
            char *ply = f ? s_attr(f, "plyFile") : NULL;
            if (ply) {
                fn(ctx, ply, s_pos_line(s_line(f)));
                xmlFree(ply);
            }
        }
    }
    xmlFreeDoc(doc);
    return 0;
}

int scene_file_convert(const char *text, size_t len, const char *name, int to_json, char **out,
                       size_t *out_len, struct diag *d)
{
    *out = NULL;
    *out_len = 0;
    xmlDoc *doc = s_read_doc(text, len, name, d);
    if (!doc)
        return d->code;
    xmlNode *root = xmlDocGetRootElement(doc);
    if (!root || !s_is(root, "Scene")) {
        xmlFreeDoc(doc);
        return s_err_doc(d, name, root, "the root element must be <Scene>");
    }
    if (to_json) {
        *out = scene_json_write(root, name, d);
        xmlFreeDoc(doc);
        if (!*out)
            return d->code;
        *out_len = strlen(*out);
        return 0;
    }
    if (scene_json_doc(doc) && s_check_xml_names(root, name, d)) {
        xmlFreeDoc(doc);
        return d->code;
    }
    s_drop_json_defaults(root);
    xmlChar *mem = NULL;
    int n = 0;
    xmlDocDumpFormatMemoryEnc(doc, &mem, &n, "UTF-8", 1);
    xmlFreeDoc(doc);
    if (!mem || n <= 0) {
        xmlFree(mem);
        return diag_set(d, DIAG_EINTERNAL, name, 0, "cannot write XML");
    }
    *out = xmalloc((size_t)n + 1);
    memcpy(*out, mem, (size_t)n);
    (*out)[n] = '\0';
    *out_len = (size_t)n;
    xmlFree(mem);
    return 0;
}
