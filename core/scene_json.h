/* core/scene_json.h: the course's 2025 JSON form of a scene file (the only file that
 * includes jansson).
 *
 * Owns: turning JSON text into the element tree its XML twin parses into
 * (docs/FORMAT.md §1), and an element tree back into JSON, in the course's layout:
 * the root is {"Scene": {...}}; a key is an element; "_a" is the attribute a;
 * "_data" is the text of an element that also has attributes or children; a
 * string or a number is the text of an element that has neither; an array is the
 * element repeated. One reader (scene_file.c) then applies every rule of the
 * format to both forms, so a JSON scene and its XML twin give the same scene.
 *
 * jansson parses, checks and decodes the text (its errors carry line and column);
 * it keeps no positions, so the line and column where each value starts are taken
 * from the text once jansson has accepted it, and every element and text node of
 * the tree carries its own (scene_json_pos). A number keeps the digits it was
 * written with, so that "0.1" and 0.1 are the same value. Inside a string, a
 * token's column counts the string's decoded characters, so it is exact unless an
 * escape (\n, \u00e9) comes before the token in that string.
 *
 * Not here: the meaning of any element (scene_file.c). */
#ifndef TESSERA_CORE_SCENE_JSON_H
#define TESSERA_CORE_SCENE_JSON_H

#include <limits.h>
#include <stddef.h>

#include <libxml/tree.h>

#include "base/diag.h"

/* A position packs a 1-based line and column as line * SCENE_JSON_COLS + column;
 * columns count characters and saturate at SCENE_JSON_COLS - 1. */
#define SCENE_JSON_COLS (1L << 20)

/* The line and the column of a position (0 when unknown); lines saturate at INT_MAX. */
static inline int scene_json_pos_line(long pos)
{
    long l = pos / SCENE_JSON_COLS;
    return l > INT_MAX ? INT_MAX : (int)l;
}
static inline int scene_json_pos_col(long pos) { return (int)(pos % SCENE_JSON_COLS); }

/* Most levels of nesting accepted; the format needs six. */
#define SCENE_JSON_MAX_NESTING 64
/* Most values (objects, arrays, strings, numbers, literals) in one document: the
 * course's largest scene has a few thousand; each costs a few hundred bytes as a tree. */
#define SCENE_JSON_MAX_VALUES (1 << 21)

/* Bytes of a UTF-8 byte order mark and white space at the start of text: len for a
 * text that holds nothing else. */
size_t scene_json_lead(const char *text, size_t len);

/* 1 if `text` (after scene_json_lead) starts as a JSON document would rather than as
 * XML ('<'); 0 otherwise. */
int scene_json_sniff(const char *text, size_t len);

/* Parses JSON text into an element tree rooted at <Scene>. `name` is the file name
 * used in diagnostics ("x.json:12:5: ..."). Returns NULL with *d set. Free the
 * result with xmlFreeDoc. */
xmlDoc *scene_json_read(const char *text, size_t len, const char *name, struct diag *d);

/* 1 if doc was made by scene_json_read. */
int scene_json_doc(const xmlDoc *doc);

/* The position (see SCENE_JSON_COLS) where the value of an element or text node of
 * a scene_json_read tree starts; 0 when unknown. */
long scene_json_pos(const xmlNode *n);

/* The tree under `root` (a <Scene> element of either form) as JSON text in the
 * course's layout, ending in a newline: values trimmed, runs of white space made
 * one space, "_type" given to VertexData ("xyz") and to inline Faces ("triangle")
 * as the course's files have it. Returns a malloc'ed string, or NULL with *d set. */
char *scene_json_write(const xmlNode *root, const char *name, struct diag *d);

#endif
