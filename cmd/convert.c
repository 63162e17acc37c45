/* cmd/convert.c: tessera convert: a scene file from XML to the course's JSON and back. */
#include <dirent.h>
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "base/diag.h"
#include "base/fileio.h"
#include "base/xmalloc.h"
#include "cmd/cmd.h"
#include "cmd/inputs.h"
#include "core/scene_file.h"

/* Largest scene file read (as the loader's own limit). */
#define S_MAX_BYTES ((size_t)1 << 30)

static void s_help(FILE *f)
{
    fprintf(f, "usage: tessera convert [--to xml|json] IN OUT\n"
               "\n"
               "Writes the scene file IN (XML or JSON, told apart by content) in the other form,\n"
               "in the course's layout: 2024's XML or 2025's JSON. OUT's extension (.xml, .json)\n"
               "or --to says which; OUT '-' writes to standard output (give --to).\n"
               "If IN is a directory, every .xml and .json file in it is converted into the\n"
               "directory OUT (made if absent) under the same name with the other extension.\n"
               "\n"
               "The elements, attributes and values are kept; white space inside values is\n"
               "made single spaces, XML comments are dropped, and siblings of one name come\n"
               "together (JSON has one key per name). plyFile paths are kept as written, so\n"
               "they resolve from OUT only beside IN or where the PLY files are copied too.\n"
               "OUT is written whole or not at all.\n");
}

static int s_report(const struct diag *d)
{
    char line[DIAG_FILE_MAX + DIAG_MSG_MAX + 16];
    diag_format(d, line, sizeof line);
    fprintf(stderr, "tessera convert: %s\n", line);
    return diag_exit_status(d->code);
}

struct s_ply_check {
    char dir[4096];
    char missing[1024];
    int n;     /* PLY files not found */
    int files; /* scene files naming one */
};

static void s_check_ply(void *ctx, const char *rel, int line)
{
    (void)line;
    struct s_ply_check *c = ctx;
    char path[8192];
    struct stat st;
    if (rel[0] == '/')
        snprintf(path, sizeof path, "%s", rel);
    else
        snprintf(path, sizeof path, "%s/%s", c->dir, rel);
    if (stat(path, &st) != 0) {
        if (!c->n++)
            snprintf(c->missing, sizeof c->missing, "%.1000s", path);
    }
}

/* Converts one file; to_json: 1 JSON, 0 XML. PLY files not found from OUT's folder
 * are counted into *agg when given, else said at once. */
static int s_convert_file(const char *in, const char *out, int to_json, struct s_ply_check *agg)
{
    struct diag d;
    diag_clear(&d);
    char *text, *res;
    size_t len, res_len;
    if (fileio_read_all(in, S_MAX_BYTES, &text, &len, &d) != 0)
        return s_report(&d);
    int rc = scene_file_convert(text, len, in, to_json, &res, &res_len, &d);
    if (rc != 0) {
        free(text);
        return s_report(&d);
    }
    if (!strcmp(out, "-")) {
        int ok = fwrite(res, 1, res_len, stdout) == res_len && fflush(stdout) == 0;
        free(res);
        free(text);
        if (!ok) {
            fprintf(stderr, "tessera convert: cannot write to standard output: %s\n",
                    strerror(errno));
            return 1;
        }
        return 0;
    }
    struct fileio_tmp t;
    rc = fileio_tmp_open(&t, out, &d);
    if (rc == 0) {
        if (fwrite(res, 1, res_len, t.f) != res_len) {
            diag_set_errno(&d, DIAG_EIO, errno, out, 0, "cannot write: %s", strerror(errno));
            fileio_tmp_abort(&t);
            rc = DIAG_EIO;
        } else {
            rc = fileio_tmp_commit(&t, &d);
        }
    }
    free(res);
    if (rc != 0) {
        free(text);
        return s_report(&d);
    }
    /* plyFile paths are relative to the scene file: say if they do not reach from OUT */
    struct s_ply_check c;
    memset(&c, 0, sizeof c);
    fileio_dirname(out, c.dir, sizeof c.dir);
    diag_clear(&d);
    scene_file_list_plys(text, len, in, s_check_ply, &c, &d);
    free(text);
    if (c.n && agg) {
        if (!agg->files++)
            snprintf(agg->missing, sizeof agg->missing, "%s", c.missing);
        agg->n += c.n;
    } else if (c.n)
        fprintf(stderr,
                "tessera convert: note: %s names %d PLY file%s not found from its folder (such as "
                "%s): copy them beside it or give absolute plyFile paths\n",
                out, c.n, c.n > 1 ? "s" : "", c.missing);
    return 0;
}

static int s_convert_dir(const char *in, const char *out, int to)
{
    if (mkdir(out, 0777) != 0 && errno != EEXIST) {
        fprintf(stderr, "tessera convert: cannot make the folder %s: %s\n", out, strerror(errno));
        return 1;
    }
    DIR *dir = opendir(in);
    if (!dir) {
        fprintf(stderr, "tessera convert: cannot read the folder %s: %s\n", in, strerror(errno));
        return 1;
    }
    int done = 0, status = 0;
    struct s_ply_check agg;
    memset(&agg, 0, sizeof agg);
    struct dirent *e;
    while ((e = readdir(dir)) != NULL) {
        int is_xml = inputs_has_suffix(e->d_name, ".xml"),
            is_json = inputs_has_suffix(e->d_name, ".json");
        if (e->d_name[0] == '.' || (!is_xml && !is_json))
            continue;
        int to_json = to >= 0 ? to : is_xml;
        if (to_json == is_json)
            continue; /* already in the form asked for */
        size_t stem = strlen(e->d_name) - (is_xml ? 4 : 5);
        char src[4096], dst[4096];
        snprintf(src, sizeof src, "%s/%s", in, e->d_name);
        snprintf(dst, sizeof dst, "%s/%.*s%s", out, (int)stem, e->d_name,
                 to_json ? ".json" : ".xml");
        int rc = s_convert_file(src, dst, to_json, &agg);
        if (rc && !status)
            status = rc;
        done += rc == 0;
    }
    closedir(dir);
    if (agg.files)
        fprintf(stderr,
                "tessera convert: note: %d of the %d files written into %s name PLY files not "
                "found from there (such as %s): copy them beside them or give absolute plyFile "
                "paths\n",
                agg.files, done, out, agg.missing);
    if (!done && !status) {
        fprintf(stderr, "tessera convert: no scene files to convert in %s\n", in);
        return 2;
    }
    return status;
}

int cmd_convert(int argc, char **argv)
{
    int to = -1; /* -1: from OUT's name, 1 JSON, 0 XML */
    const char *pos[2] = {NULL, NULL};
    int npos = 0;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (!strcmp(a, "--help") || !strcmp(a, "-h")) {
            s_help(stdout);
            return 0;
        }
        if (!strcmp(a, "--to") || !strncmp(a, "--to=", 5)) {
            const char *t = a[4] == '=' ? a + 5 : i + 1 < argc ? argv[++i] : "";
            if (strcmp(t, "xml") && strcmp(t, "json")) {
                fprintf(stderr, "tessera convert: --to takes xml or json, not '%s'\n", t);
                return 2;
            }
            to = !strcmp(t, "json");
        } else if (a[0] == '-' && a[1]) {
            fprintf(stderr, "tessera convert: unknown option %s (see tessera convert --help)\n", a);
            return 2;
        } else if (npos < 2 && a[0]) {
            pos[npos++] = a;
        } else {
            npos = 3;
        }
    }
    if (npos != 2) {
        fprintf(stderr, "tessera convert: give IN and OUT (see tessera convert --help)\n");
        return 2;
    }
    const char *in = pos[0], *out = pos[1];
    struct stat st;
    if (stat(in, &st) == 0 && S_ISDIR(st.st_mode)) {
        if (!strcmp(out, "-")) {
            fprintf(stderr, "tessera convert: a folder IN needs a folder OUT, not '-'\n");
            return 2;
        }
        return s_convert_dir(in, out, to);
    }
    if (to < 0) {
        if (inputs_has_suffix(out, ".json"))
            to = 1;
        else if (inputs_has_suffix(out, ".xml"))
            to = 0;
        else {
            fprintf(stderr, "tessera convert: %s: name it .xml or .json, or give --to xml|json\n",
                    out);
            return 2;
        }
    }
    struct stat so;
    if (strcmp(out, "-") && stat(out, &so) == 0 && so.st_dev == st.st_dev &&
        so.st_ino == st.st_ino) {
        fprintf(stderr, "tessera convert: %s: IN and OUT are the same file\n", out);
        return 2;
    }
    return s_convert_file(in, out, to, NULL);
}
