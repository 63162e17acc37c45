/* cmd/inputs.c: see inputs.h. */
#include "cmd/inputs.h"

#include <dirent.h>
#include <glob.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "base/xmalloc.h"

int inputs_natural_cmp(const char *a, const char *b)
{
    while (*a && *b) {
        if (*a >= '0' && *a <= '9' && *b >= '0' && *b <= '9') {
            const char *ea = a, *eb = b;
            while (*a == '0')
                a++;
            while (*b == '0')
                b++;
            const char *sa = a, *sb = b;
            while (*a >= '0' && *a <= '9')
                a++;
            while (*b >= '0' && *b <= '9')
                b++;
            size_t la = (size_t)(a - sa), lb = (size_t)(b - sb);
            if (la != lb)
                return la < lb ? -1 : 1;
            int c = memcmp(sa, sb, la);
            if (c)
                return c;
            /* equal numbers: fewer leading zeros first, then go on */
            if ((sa - ea) != (sb - eb))
                return (sa - ea) < (sb - eb) ? -1 : 1;
            continue;
        }
        if (*a != *b)
            return (unsigned char)*a < (unsigned char)*b ? -1 : 1;
        a++, b++;
    }
    return *a ? 1 : *b ? -1 : 0;
}

static int s_cmp(const void *x, const void *y)
{
    return inputs_natural_cmp(*(char *const *)x, *(char *const *)y);
}

static void s_push(char ***list, int *n, const char *s)
{
    *list = xreallocarray(*list, (size_t)*n + 1, sizeof **list);
    (*list)[(*n)++] = xstrdup(s);
}

int inputs_has_suffix(const char *name, const char *suffix)
{
    size_t l = strlen(name), k = strlen(suffix);
    return l >= k && !strcmp(name + l - k, suffix);
}

/* 1 if `dir` holds the .json twin of the .xml file `name`. */
static int s_has_json_twin(const char *dir, const char *name)
{
    char path[4096];
    struct stat st;
    int n = snprintf(path, sizeof path, "%s/%.*s.json", dir, (int)(strlen(name) - 4), name);
    return n > 0 && (size_t)n < sizeof path && stat(path, &st) == 0 && S_ISREG(st.st_mode);
}

int inputs_expand(char *const *args, int nargs, char ***out, int *n_out, int *twins, struct diag *d)
{
    char **list = NULL;
    int n = 0;
    if (twins)
        *twins = 0;
    for (int i = 0; i < nargs; i++) {
        const char *a = args[i];
        struct stat st;
        if (stat(a, &st) == 0 && S_ISDIR(st.st_mode)) {
            DIR *dir = opendir(a);
            int found = 0;
            struct dirent *e;
            while (dir && (e = readdir(dir)) != NULL) {
                int xml = inputs_has_suffix(e->d_name, ".xml");
                if (e->d_name[0] == '.' || (!xml && !inputs_has_suffix(e->d_name, ".json")))
                    continue;
                if (xml && s_has_json_twin(a, e->d_name)) {
                    if (twins)
                        ++*twins;
                    continue;
                }
                char path[4096];
                size_t al = strlen(a);
                while (al > 1 && a[al - 1] == '/')
                    al--; /* "frames/" gives frames/f.xml, not frames//f.xml */
                snprintf(path, sizeof path, "%.*s/%s", (int)al, a, e->d_name);
                s_push(&list, &n, path);
                found++;
            }
            if (dir)
                closedir(dir);
            if (!found) {
                inputs_free(list, n);
                return diag_set(d, DIAG_EUSAGE, NULL, 0,
                                "no .xml or .json scene files in directory %s", a);
            }
        } else if (strpbrk(a, "*?[") && stat(a, &st) != 0) {
            glob_t g;
            int rc = glob(a, 0, NULL, &g);
            if (rc != 0 || g.gl_pathc == 0) {
                if (rc == 0)
                    globfree(&g);
                inputs_free(list, n);
                return diag_set(d, DIAG_EUSAGE, NULL, 0, "no scene files match %s", a);
            }
            for (size_t k = 0; k < g.gl_pathc; k++)
                s_push(&list, &n, g.gl_pathv[k]);
            globfree(&g);
        } else {
            s_push(&list, &n, a); /* a missing file is reported when it is loaded */
        }
    }
    qsort(list, (size_t)n, sizeof *list, s_cmp);
    *out = list;
    *n_out = n;
    return 0;
}

void inputs_free(char **list, int n)
{
    for (int i = 0; i < n; i++)
        free(list[i]);
    free(list);
}
