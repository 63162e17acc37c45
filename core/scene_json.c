/* core/scene_json.c: JSON scene text to and from the element tree; see scene_json.h. */
#include "core/scene_json.h"

#include <limits.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <jansson.h>
#include <libxml/parser.h>

#include "base/xmalloc.h"

/* doc->_private of a tree made here; node->_private holds the node's position. */
static const char s_json_marker = 'j';

int scene_json_doc(const xmlDoc *doc) { return doc && doc->_private == &s_json_marker; }

long scene_json_pos(const xmlNode *n)
{
    return n && scene_json_doc(n->doc) ? (long)(intptr_t)n->_private : 0;
}

/* Length of a UTF-8 byte order mark at the start of text, or 0. */
static size_t s_bom(const char *t, size_t n)
{
    return n >= 3 && !memcmp(t, "\xEF\xBB\xBF", 3) ? 3 : 0;
}

static int s_ws(unsigned char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n'; }

size_t scene_json_lead(const char *text, size_t len)
{
    size_t i = s_bom(text, len);
    while (i < len && s_ws((unsigned char)text[i]))
        i++;
    return i;
}

int scene_json_sniff(const char *text, size_t len)
{
    size_t i = scene_json_lead(text, len);
    if (i == len)
        return 0;
    unsigned char c = (unsigned char)text[i];
    return c == '{' || c == '[' || c == '"' || c == '-' || (c >= '0' && c <= '9') || c == 't' ||
           c == 'f' || c == 'n';
}

/* ---- where each value starts ------------------------------------------------------ */

/* A value of the text, in document order (the order of a pre-order walk of the
 * tree jansson builds: objects iterate in insertion order, and duplicate keys are
 * refused). `start`..`end` are the bytes of a number, for its own digits, or of a
 * lifted string's content. */
struct s_val {
    long pos;
    size_t start, end;
    int lifted;
};

/* jansson reads a string a character at a time, which makes it several times slower
 * than libxml2 on the long strings of numbers that meshes are written in. A string
 * value of at least S_LIFT_MIN bytes that needs no decoding (printable ASCII, no
 * escape) is therefore "lifted": jansson parses the document with that string
 * emptied, and its value is taken from the text, where it is exactly what jansson
 * would have decoded. Anything else, and every error, is jansson's. */
#define S_LIFT_MIN 64

struct s_scan {
    struct s_val *v;
    size_t n, cap;
    size_t lifted; /* bytes of lifted strings */
};

static void s_add(struct s_scan *S, long line, long col, size_t start)
{
    if (S->n == S->cap) {
        S->cap = S->cap ? S->cap * 2 : 256;
        S->v = xreallocarray(S->v, S->cap, sizeof *S->v);
    }
    if (col >= SCENE_JSON_COLS)
        col = SCENE_JSON_COLS - 1;
    S->v[S->n++] = (struct s_val){line * SCENE_JSON_COLS + col, start, start, 0};
}

/* Lists the values of a text, marking the strings to lift. On a text jansson accepts
 * (every string closed, every bracket matched) the list is exact; on any other text
 * it is only used to bound the size and is then thrown away. Columns count
 * characters: bytes that do not continue a UTF-8 sequence. */
static void s_scan_values(const char *t, size_t n, struct s_scan *S)
{
    char stack[2048 + 2];
    size_t depth = 0, i = 0;
    long line = 1, col = 1;
    int want_value = 1; /* the next token is a value (or closes an empty container) */
    while (i < n) {
        unsigned char c = (unsigned char)t[i];
        if (c == '\n') {
            line++, col = 1, i++;
            continue;
        }
        if (s_ws(c)) {
            col++, i++;
            continue;
        }
        if (c == '}' || c == ']') {
            depth -= depth > 0;
            want_value = 0, col++, i++;
            continue;
        }
        if (c == ',') {
            want_value = depth > 0 && stack[depth - 1] == '[';
            col++, i++;
            continue;
        }
        if (c == ':') {
            want_value = 1, col++, i++;
            continue;
        }
        int is_value = want_value;
        if (is_value)
            s_add(S, line, col, i);
        if (c == '"') { /* a key or a string value: skip to the closing quote */
            size_t from = i + 1;
            int plain = 1; /* printable ASCII without escapes */
            for (i++, col++; i < n && t[i] != '"'; i++) {
                unsigned char b = (unsigned char)t[i];
                if (b == '\\' && i + 1 < n)
                    i++, col += 2, plain = 0; /* an escape: two characters of the text */
                else if ((b & 0xC0) != 0x80)
                    col++;
                plain &= b >= 0x20 && b < 0x80;
            }
            if (is_value && plain && i < n && i - from >= S_LIFT_MIN) {
                struct s_val *v = &S->v[S->n - 1];
                v->start = from, v->end = i, v->lifted = 1;
                S->lifted += i - from;
            }
            i++, col++;
            want_value = 0;
        } else if (c == '{' || c == '[') {
            if (depth < sizeof stack)
                stack[depth++] = (char)c;
            want_value = c == '[';
            col++, i++;
        } else { /* number, true, false, null */
            while (i < n && !s_ws((unsigned char)t[i]) && t[i] != ',' && t[i] != ']' && t[i] != '}')
                i++, col++;
            if (is_value)
                S->v[S->n - 1].end = i;
            want_value = 0;
        }
    }
}

/* ---- JSON to elements ------------------------------------------------------------- */

/* Values in v, v included (jansson's own depth limit bounds the recursion). */
static size_t s_count(json_t *v)
{
    size_t n = 1, i;
    const char *k;
    json_t *x;
    if (json_is_object(v))
        json_object_foreach(v, k, x) n += s_count(x);
    else if (json_is_array(v))
        json_array_foreach(v, i, x) n += s_count(x);
    return n;
}

struct s_build {
    const char *name;
    const char *text;
    struct diag *d;
    xmlDoc *doc;
    const struct s_scan *S;
    size_t k; /* next value of S */
};

static long s_take(struct s_build *B, const struct s_val **v)
{
    static const struct s_val none = {0, 0, 0, 0};
    *v = B->k < B->S->n ? &B->S->v[B->k] : &none;
    B->k++;
    return (*v)->pos;
}

static int s_fail(struct s_build *B, long pos, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

static int s_fail(struct s_build *B, long pos, const char *fmt, ...)
{
    char msg[DIAG_MSG_MAX];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    diag_set_at(B->d, DIAG_EINPUT, B->name, scene_json_pos_line(pos), scene_json_pos_col(pos), "%s",
                msg);
    return -1;
}

static const char *s_kind(const json_t *v)
{
    switch (json_typeof(v)) {
    case JSON_OBJECT:
        return "an object";
    case JSON_ARRAY:
        return "an array";
    case JSON_STRING:
        return "a string";
    case JSON_INTEGER:
    case JSON_REAL:
        return "a number";
    case JSON_TRUE:
        return "true";
    case JSON_FALSE:
        return "false";
    default:
        return "null";
    }
}

/* The text a string or number stands for (a number as written), or NULL. */
static const char *s_scalar(struct s_build *B, const json_t *v, const struct s_val *at, size_t *len)
{
    if (at->lifted && json_is_string(v)) {
        *len = at->end - at->start;
        return B->text + at->start;
    }
    if (json_is_string(v)) {
        *len = json_string_length(v);
        return json_string_value(v);
    }
    if (json_is_number(v)) {
        *len = at->end - at->start;
        return B->text + at->start;
    }
    return NULL;
}

static int s_oom(struct s_build *B)
{
    return diag_set(B->d, DIAG_ELIMIT, B->name, 0, "out of memory reading the scene"), -1;
}

static int s_text_node(struct s_build *B, xmlNode *parent, const char *s, size_t len, long pos)
{
    if (len > (size_t)INT_MAX)
        return s_fail(B, pos, "a string longer than 2 GiB");
    xmlNode *t = xmlNewDocTextLen(B->doc, (const xmlChar *)s, (int)len);
    if (!t)
        return s_oom(B);
    t->_private = (void *)(intptr_t)pos;
    xmlAddChild(parent, t);
    return 0;
}

static int s_members(struct s_build *B, xmlNode *el, const json_t *obj, int level);

/* The value `v` of key `key` under `parent`: one element, or one per array item. */
static int s_value(struct s_build *B, xmlNode *parent, const char *key, const json_t *v, int level)
{
    const struct s_val *at;
    long pos = s_take(B, &at);
    if (json_is_array(v)) {
        size_t i;
        const json_t *item;
        json_array_foreach(v, i, item)
        {
            if (json_is_array(item))
                return s_fail(B, B->k < B->S->n ? B->S->v[B->k].pos : pos,
                              "%s: an array inside an array (repeat the key's objects in one "
                              "array)",
                              key);
            if (s_value(B, parent, key, item, level))
                return -1;
        }
        return 0;
    }
    if (level > SCENE_JSON_MAX_NESTING)
        return s_fail(B, pos, "%s: nested more than %d levels deep", key, SCENE_JSON_MAX_NESTING);
    size_t len;
    const char *s = s_scalar(B, v, at, &len);
    if (!s && !json_is_object(v) && !json_is_null(v))
        return s_fail(B, pos, "%s is %s: expected an object, a string, a number or null", key,
                      s_kind(v));
    if (!key[0])
        return s_fail(B, pos, "an empty key");
    xmlNode *el = xmlNewDocNode(B->doc, NULL, (const xmlChar *)key, NULL);
    if (!el)
        return s_oom(B);
    el->_private = (void *)(intptr_t)pos;
    xmlAddChild(parent, el);
    if (s) /* a string's text starts after its quote */
        return s_text_node(B, el, s, len, json_is_string(v) ? pos + 1 : pos);
    return json_is_null(v) ? 0 : s_members(B, el, v, level + 1); /* null: an empty element */
}

static int s_members(struct s_build *B, xmlNode *el, const json_t *obj, int level)
{
    const char *key;
    const json_t *v;
    json_object_foreach((json_t *)obj, key, v)
    {
        if (key[0] != '_') {
            if (s_value(B, el, key, v, level))
                return -1;
            continue;
        }
        const struct s_val *at;
        long pos = s_take(B, &at);
        size_t len;
        const char *s = json_is_null(v) ? (len = 0, "") : s_scalar(B, v, at, &len);
        if (!s)
            return s_fail(B, pos, "%s of %s is %s: expected a string, a number or null", key,
                          (const char *)el->name, s_kind(v));
        if (!strcmp(key, "_data")) {
            if (s_text_node(B, el, s, len, json_is_string(v) ? pos + 1 : pos))
                return -1;
        } else if (!key[1]) {
            return s_fail(B, pos, "'_' is not an attribute name");
        } else {
            char *val = xmalloc(len + 1);
            memcpy(val, s, len);
            val[len] = '\0';
            xmlAttr *a = xmlSetProp(el, (const xmlChar *)key + 1, (const xmlChar *)val);
            free(val);
            if (!a)
                return s_oom(B);
        }
    }
    return 0;
}

xmlDoc *scene_json_read(const char *text, size_t len, const char *name, struct diag *d)
{
    size_t bom = s_bom(text, len);
    text += bom, len -= bom;
    /* the scan first (it is safe on any text): a document of more values than a scene
     * can mean is refused before jansson and libxml2 spend ~400 bytes on each */
    struct s_scan S = {NULL, 0, 0, 0};
    s_scan_values(text, len, &S);
    if (S.n > SCENE_JSON_MAX_VALUES) {
        long at = S.v[SCENE_JSON_MAX_VALUES].pos;
        free(S.v);
        diag_set_at(d, DIAG_ELIMIT, name, scene_json_pos_line(at), scene_json_pos_col(at),
                    "more than %d JSON values (numbers of a mesh go in one string, as "
                    "\"_data\": \"1 2 3 ...\")",
                    SCENE_JSON_MAX_VALUES);
        return NULL;
    }
    json_error_t e;
    const size_t flags = JSON_REJECT_DUPLICATES | JSON_DECODE_ANY;
    json_t *root = NULL;
    if (S.lifted) { /* the text without the lifted strings' content */
        char *lean = xmalloc(len - S.lifted + 1), *w = lean;
        size_t from = 0;
        for (size_t k = 0; k < S.n; k++) {
            if (!S.v[k].lifted)
                continue;
            memcpy(w, text + from, S.v[k].start - from);
            w += S.v[k].start - from;
            from = S.v[k].end;
        }
        memcpy(w, text + from, len - from);
        w += len - from;
        root = json_loadb(lean, (size_t)(w - lean), flags, &e);
        free(lean);
    }
    if (!root) /* no string lifted, or an error: then its place in the text as it is */
        root = json_loadb(text, len, flags, &e);
    if (!root) {
        free(S.v);
        const char *msg = e.text;
        if (strstr(msg, "JSON_ALLOW_NUL"))
            msg = "\\u0000 (a NUL character) is not allowed in a scene file";
        diag_set_at(d, DIAG_EINPUT, name, e.line > 0 ? e.line : 0, e.column > 0 ? e.column : 0,
                    "malformed JSON: %s", msg);
        return NULL;
    }
    struct s_build B = {name, text, d, NULL, &S, 0};
    B.doc = xmlNewDoc((const xmlChar *)"1.0");
    B.doc->_private = (void *)&s_json_marker;
    const struct s_val *at;
    long pos = s_take(&B, &at);
    const json_t *scene = json_is_object(root) ? json_object_get(root, "Scene") : NULL;
    int rc = 0;
    if (!json_is_object(root)) {
        rc = s_fail(&B, pos, "the document is %s: expected {\"Scene\": {...}}", s_kind(root));
    } else if (!scene) {
        rc = s_fail(&B, pos, "the document has no \"Scene\" key");
    } else if (json_object_size(root) != 1) {
        const char *key;
        json_t *v;
        size_t k = 1; /* the values of the root's members, each with its subtree */
        json_object_foreach(root, key, v)
        {
            if (strcmp(key, "Scene"))
                break;
            k += s_count(v);
        }
        rc = s_fail(&B, k < S.n ? S.v[k].pos : pos,
                    "the document has the key \"%s\" beside \"Scene\"", key);
    } else if (!json_is_object(scene)) {
        rc = s_fail(&B, S.n > 1 ? S.v[1].pos : pos, "Scene is %s: expected an object",
                    s_kind(scene));
    } else {
        xmlNode *holder =
            B.doc ? xmlNewDocNode(B.doc, NULL, (const xmlChar *)"holder", NULL) : NULL;
        xmlDocSetRootElement(B.doc, holder);
        rc = s_value(&B, holder, "Scene", scene, 1);
        if (rc == 0) {
            xmlNode *el = holder->children;
            xmlUnlinkNode(el);
            xmlDocSetRootElement(B.doc, el);
            xmlFreeNode(holder);
        }
    }
    if (rc == 0 && B.k != S.n)
        rc = diag_set(d, DIAG_EINTERNAL, name, 0,
                      "JSON positions out of step (%zu values read, %zu found)", B.k, S.n);
    json_decref(root);
    free(S.v);
    if (rc) {
        xmlFreeDoc(B.doc);
        return NULL;
    }
    return B.doc;
}

/* ---- elements to JSON --------------------------------------------------------------- */

/* Text of n's text children, trimmed, each run of white space one space. */
static char *s_norm_text(const xmlNode *n)
{
    size_t cap = 0;
    for (const xmlNode *c = n->children; c; c = c->next)
        if ((c->type == XML_TEXT_NODE || c->type == XML_CDATA_SECTION_NODE) && c->content)
            cap += strlen((const char *)c->content) + 1;
    char *out = xmalloc(cap + 1), *w = out;
    int space = 0;
    for (const xmlNode *c = n->children; c; c = c->next) {
        if ((c->type != XML_TEXT_NODE && c->type != XML_CDATA_SECTION_NODE) || !c->content) {
            space |= c->type == XML_COMMENT_NODE; /* a comment separates tokens */
            continue;
        }
        for (const char *p = (const char *)c->content; *p; p++) {
            if (s_ws((unsigned char)*p)) {
                space = 1;
                continue;
            }
            if (space && w > out)
                *w++ = ' ';
            space = 0;
            *w++ = *p;
        }
    }
    *w = '\0';
    return out;
}

static int s_is_el(const xmlNode *n, const char *name)
{
    return n && n->type == XML_ELEMENT_NODE && !strcmp((const char *)n->name, name);
}

/* Adds v under key k of object o: the first one as it is, more of them as an array. */
static void s_put(json_t *o, const char *k, json_t *v)
{
    json_t *old = json_object_get(o, k);
    if (!old) {
        json_object_set_new(o, k, v);
    } else if (json_is_array(old)) {
        json_array_append_new(old, v);
    } else {
        json_t *a = json_array();
        json_array_append(a, old);
        json_array_append_new(a, v);
        json_object_set_new(o, k, a);
    }
}

/* s_put, unless o[k] already holds a value equal to v (a definition repeated as it was). */
static void s_put_new(json_t *o, const char *k, json_t *v)
{
    json_t *old = json_object_get(o, k);
    int dup = old && json_equal(old, v);
    size_t i;
    json_t *item;
    if (json_is_array(old))
        json_array_foreach(old, i, item) dup |= json_equal(item, v);
    if (dup)
        json_decref(v);
    else
        s_put(o, k, v);
}

/* 1 for the object of a block of definitions: children only, no attribute, no text. */
static int s_is_block(const json_t *v)
{
    if (!json_is_object(v))
        return 0;
    const char *k;
    json_t *x;
    json_object_foreach((json_t *)v, k, x) if (k[0] == '_' || json_is_string(x)) return 0;
    return 1;
}

static json_t *s_elem(const xmlNode *n)
{
    char *text = s_norm_text(n);
    int has_children = 0;
    for (const xmlNode *c = n->children; c && !has_children; c = c->next)
        has_children = c->type == XML_ELEMENT_NODE;
    /* the course's default "_type", always after the other attributes (so that a
     * conversion's output is a fixed point, wherever a type attribute stood) */
    const char *type = NULL;
    if (s_is_el(n, "VertexData"))
        type = "xyz";
    else if (s_is_el(n, "Faces") && !xmlHasProp((xmlNode *)n, (const xmlChar *)"plyFile"))
        type = "triangle";
    xmlChar *given = xmlGetProp((xmlNode *)n, (const xmlChar *)"type");
    int keep_type = type && given && strcmp((const char *)given, type); /* not the default */
    if (keep_type)
        type = NULL;
    xmlFree(given);
    if (!n->properties && !has_children && !type) {
        json_t *s =
            text[0] ? json_string(text) : json_null(); /* empty: null, as the course has it */
        free(text);
        return s ? s : json_string("");
    }
    json_t *o = json_object();
    for (const xmlAttr *a = n->properties; a; a = a->next) {
        if (type && !strcmp((const char *)a->name, "type"))
            continue; /* the default: written last */
        xmlChar *v = xmlNodeGetContent((const xmlNode *)a);
        char key[512];
        snprintf(key, sizeof key, "_%s", (const char *)a->name);
        json_object_set_new(o, key, json_string(v ? (const char *)v : ""));
        xmlFree(v);
    }
    if (type)
        json_object_set_new(o, "_type", json_string(type));
    if (text[0])
        json_object_set_new(o, "_data", json_string(text));
    free(text);
    /* siblings of one name become one array, at the place of the first; in <Scene>,
     * a second block of definitions (two <Transformations>) joins the first, without
     * the definitions it repeats as they were, as the course's files have it and as
     * the format reads it (docs/FORMAT.md §2) */
    int scene = s_is_el(n, "Scene");
    for (const xmlNode *c = n->children; c; c = c->next) {
        if (c->type != XML_ELEMENT_NODE)
            continue;
        const char *k = (const char *)c->name;
        json_t *v = s_elem(c), *old = json_object_get(o, k);
        if (scene && old && s_is_block(old) && s_is_block(v)) {
            const char *ck;
            json_t *cv;
            json_object_foreach(v, ck, cv)
            {
                if (json_is_array(cv)) {
                    size_t i;
                    json_t *item;
                    json_array_foreach(cv, i, item) s_put_new(old, ck, json_incref(item));
                } else {
                    s_put_new(old, ck, json_incref(cv));
                }
            }
            json_decref(v);
        } else {
            s_put(o, k, v);
        }
    }
    return o;
}

char *scene_json_write(const xmlNode *root, const char *name, struct diag *d)
{
    if (!s_is_el(root, "Scene")) {
        diag_set(d, DIAG_EINPUT, name, 0, "the root element must be <Scene>");
        return NULL;
    }
    json_t *doc = json_object();
    json_object_set_new(doc, "Scene", s_elem(root));
    char *s = json_dumps(doc, JSON_INDENT(2) | JSON_PRESERVE_ORDER);
    json_decref(doc);
    if (!s) {
        diag_set(d, DIAG_EINTERNAL, name, 0, "cannot write JSON (text that is not UTF-8?)");
        return NULL;
    }
    size_t l = strlen(s);
    char *out = xmalloc(l + 2);
    memcpy(out, s, l);
    out[l] = '\n', out[l + 1] = '\0';
    free(s);
    return out;
}
