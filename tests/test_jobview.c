/* tests/test_jobview.c: cmd/jobview.h's views of a service's records, and
 * remote_clean, through which every string from the network is shown: control
 * characters and bytes that are not UTF-8 never reach a terminal or a JSON
 * string; tables line up; JSON has the documented fields. cmd/ is not in
 * libtessera, so the files under test are compiled in here. */
#include "cmd/jobview.c"
#include "cmd/remote.c"
#include "tests/test.h"

static struct msg_str S(const char *s) {
    return (struct msg_str){s, (uint16_t)strlen(s)};
}

static char *
s_clean(const char *in, size_t n)
{
    static char out[256];
    remote_clean(in, strlen(in), out, n);
    return out;
}

/* What fn writes, as a string (malloc'ed). */
static char *s_capture(void (*fn)(FILE *f, void *ctx), void *ctx)
{
    FILE *f = tmpfile();
    fn(f, ctx);
    long n = ftell(f);
    char *buf = calloc(1, (size_t)n + 1);
    rewind(f);
    if (fread(buf, 1, (size_t)n, f) != (size_t)n)
        buf[0] = '\0';
    fclose(f);
    return buf;
}

static struct msg_job s_job(uint64_t id, const char *name, int state)
{
    struct msg_job j;
    memset(&j, 0, sizeof j);
    j.id = id;
    j.name = S(name);
    j.owner = S("alice");
    j.state = (uint8_t)state;
    j.priority = -5;
    j.images_done = 3;
    j.images_total = 10;
    j.tiles_done = 120;
    j.tiles_total = 400;
    j.eta_s = 65;
    j.submitted_us = 1700000000123456ull;
    j.tile = 64;
    return j;
}

TEST(clean_keeps_utf8_and_replaces_control_characters)
{
    CHECK(!strcmp(s_clean("plain name", 256), "plain name"));
    CHECK(!strcmp(s_clean("caf\xc3\xa9 \xe2\x82\xac", 256), "caf\xc3\xa9 \xe2\x82\xac"));
    CHECK(!strcmp(s_clean("a\x1b[31mb\n", 256), "a?[31mb?"));
    CHECK(!strcmp(s_clean("x\x7fy", 256), "x?y"));
    CHECK(!strcmp(s_clean("x\xc2\x9b"
                          "2Jy",
                          256),
                  "x?2Jy")); /* C1 CSI: one '?' */
}

TEST(clean_replaces_every_byte_that_is_not_utf8)
{
    CHECK(!strcmp(s_clean("a\xff"
                          "b",
                          256),
                  "a?b"));
    CHECK(!strcmp(s_clean("\xc0\xaf", 256), "??"));           /* overlong '/' */
    CHECK(!strcmp(s_clean("\xed\xa0\x80", 256), "???"));      /* a surrogate */
    CHECK(!strcmp(s_clean("ok\xe2\x82", 256), "ok??"));       /* cut short */
    CHECK(!strcmp(s_clean("\xf4\x90\x80\x80", 256), "????")); /* past U+10FFFF */
    char nul[] = {'a', 0, 'b'};
    char out[8];
    CHECK_INT(remote_clean(nul, 3, out, sizeof out), 3);
    CHECK(!strcmp(out, "a?b"));
}

TEST(clean_cuts_at_a_character_and_always_terminates)
{
    CHECK(!strcmp(s_clean("abcdef", 4), "abc"));
    CHECK(!strcmp(s_clean("ab\xc3\xa9", 4), "ab")); /* é would not fit whole */
    CHECK(!strcmp(s_clean("abc", 1), ""));
}

TEST(words_for_every_state_and_unknown_for_the_rest)
{
    CHECK(!strcmp(jobview_job_state(PROTO_JOB_QUEUED), "queued"));
    CHECK(!strcmp(jobview_job_state(PROTO_JOB_RUNNING), "running"));
    CHECK(!strcmp(jobview_job_state(PROTO_JOB_PAUSED), "paused"));
    CHECK(!strcmp(jobview_job_state(PROTO_JOB_DONE), "done"));
    CHECK(!strcmp(jobview_job_state(PROTO_JOB_FAILED), "failed"));
    CHECK(!strcmp(jobview_job_state(PROTO_JOB_CANCELLED), "cancelled"));
    CHECK(!strcmp(jobview_job_state(0), "unknown"));
    CHECK(!strcmp(jobview_job_state(7), "unknown"));
    CHECK(!strcmp(jobview_worker_state(PROTO_WORKER_SILENT), "silent"));
    CHECK(!strcmp(jobview_image_state(PROTO_IMAGE_WRITTEN), "written"));
    CHECK(jobview_finished(PROTO_JOB_CANCELLED) && !jobview_finished(PROTO_JOB_PAUSED));
}

TEST(times_are_iso8601_utc_and_durations_short)
{
    char t[64];
    jobview_time(0, t, sizeof t);
    CHECK(!strcmp(t, "1970-01-01T00:00:00Z"));
    jobview_time(1700000000123456ull, t, sizeof t);
    CHECK(!strcmp(t, "2023-11-14T22:13:20Z"));
    jobview_time(UINT64_MAX, t, sizeof t); /* a year no calendar reaches */
    CHECK(t[0] != '\0');
    jobview_duration(4.3, t, sizeof t);
    CHECK(!strcmp(t, "4.3s"));
    jobview_duration(185, t, sizeof t);
    CHECK(!strcmp(t, "3m05s"));
    jobview_duration(7620, t, sizeof t);
    CHECK(!strcmp(t, "2h07m"));
}

struct s_jobs {
    struct msg_job *j;
    uint32_t n;
};

static void s_print_jobs(FILE *f, void *ctx)
{
    struct s_jobs *J = ctx;
    jobview_jobs_table(f, J->j, J->n);
}

TEST_NO_LEAK(jobs_table_lines_up_its_columns)
{
    struct msg_job j[2] = {s_job(7, "anim", PROTO_JOB_RUNNING),
                           s_job(12, "a much longer name", PROTO_JOB_DONE)};
    j[1].images_failed = 2;
    j[1].images_done = 8;
    struct s_jobs J = {j, 2};
    char *out = s_capture(s_print_jobs, &J);
    char *l1 = out, *l2 = strchr(l1, '\n') + 1, *l3 = strchr(l2, '\n') + 1;
    CHECK(!strncmp(l1, "ID  NAME                OWNER  STATE", 36));
    CHECK(!strncmp(l2, "7   anim                alice  running", 38));
    CHECK_CONTAINS(l2, "3/10  ");
    CHECK_CONTAINS(l2, "1m05s\n");
    CHECK(!strncmp(l3, "12  a much longer name  alice  done", 35));
    CHECK_CONTAINS(l3, "8/10 (2 failed)");
    CHECK_CONTAINS(l3, " -\n"); /* no ETA for a job that ended */
    /* every row puts STATE at the same column */
    CHECK(strstr(l1, "STATE") - l1 == strstr(l2, "running") - l2);
    CHECK(strstr(l1, "PRIORITY") - l1 == strstr(l3, "-5") - l3);
    free(out);
}

TEST_NO_LEAK(jobs_table_cuts_long_names_and_cleans_them)
{
    char name[100];
    memset(name, 'n', sizeof name);
    name[0] = '\x1b';
    name[sizeof name - 1] = '\0';
    struct msg_job j = s_job(1, name, PROTO_JOB_QUEUED);
    j.eta_s = PROTO_NO_ETA;
    struct s_jobs J = {&j, 1};
    char *out = s_capture(s_print_jobs, &J);
    char *row = strchr(out, '\n') + 1;
    CHECK(!strchr(out, '\x1b'));
    CHECK(!strncmp(row + 4, "?nnn", 4)); /* "ID" is two wide, then two spaces */
    char *dots = strstr(row, "...");
    REQUIRE(dots != NULL);
    CHECK_INT(dots + 3 - (row + 4), JOBVIEW_MAX_CELL);
    CHECK_CONTAINS(row, " -\n"); /* no ETA yet */
    free(out);
}

TEST_NO_LEAK(an_empty_list_is_the_header_alone)
{
    struct s_jobs J = {NULL, 0};
    char *out = s_capture(s_print_jobs, &J);
    CHECK(!strcmp(out, "ID  NAME  OWNER  STATE  PRIORITY  IMAGES  ETA\n"));
    free(out);
}

static void s_print_workers(FILE *f, void *ctx)
{
    struct msg_worker *w = ctx;
    jobview_workers_table(f, w, 2);
}

TEST_NO_LEAK(workers_table_shows_rates_and_silence)
{
    struct msg_worker w[2];
    memset(w, 0, sizeof w);
    w[0] = (struct msg_worker){S("box:12"), 8, PROTO_WORKER_BUSY, 3, 1234, 250};
    w[1] = (struct msg_worker){S("old"), 2, PROTO_WORKER_SILENT, 0, 0, 185000};
    char *out = s_capture(s_print_workers, w);
    CHECK_CONTAINS(out, "NAME    THREADS  STATE   JOB  TILES/S  LAST-HEARD\n");
    CHECK_CONTAINS(out, "box:12  8        busy    3    12.34    0.2s ago\n");
    CHECK_CONTAINS(out, "old     2        silent  -    0.00     3m05s ago\n");
    free(out);
}

struct s_one {
    struct msg_job j;
    struct msg_image im[2];
};

static void s_print_lines(FILE *f, void *ctx)
{
    struct s_one *o = ctx;
    jobview_job_lines(f, &o->j, o->im, 2);
    jobview_state_line(f, &o->j);
}

TEST_NO_LEAK(one_job_as_key_value_lines_with_its_images)
{
    struct s_one o;
    o.j = s_job(12, "anim", PROTO_JOB_PAUSED);
    o.im[0] = (struct msg_image){S("f_1.png"), PROTO_IMAGE_WRITTEN, 4321};
    o.im[1] = (struct msg_image){S("f_2\n.png"), PROTO_IMAGE_PENDING, 0};
    char *out = s_capture(s_print_lines, &o);
    CHECK_CONTAINS(out, "id: 12\nname: anim\nowner: alice\nstate: paused\npriority: -5\n");
    CHECK_CONTAINS(out, "images: 3 done, 0 failed, 10 in all\ntiles: 120 of 400\neta: 1m05s\n");
    CHECK_CONTAINS(out, "submitted: 2023-11-14T22:13:20Z\ntile: 64\n");
    CHECK_CONTAINS(out, "image f_1.png: written, 4321 bytes\n");
    CHECK_CONTAINS(out, "image f_2?.png: pending\n");
    CHECK_CONTAINS(out, "job 12 anim: paused (priority -5, 3/10 images)\n");
    free(out);
}

static void s_print_json(FILE *f, void *ctx)
{
    json_t *arr = json_array();
    json_array_append_new(arr, jobview_job_json(ctx));
    jobview_print_json(f, arr);
}

TEST_NO_LEAK(job_json_has_every_field_and_null_for_no_eta)
{
    struct msg_job j = s_job(12,
                             "a\x01"
                             "b\xff",
                             PROTO_JOB_FAILED);
    j.eta_s = PROTO_NO_ETA;
    j.images_failed = 1;
    char *out = s_capture(s_print_json, &j);
    json_error_t err;
    json_t *v = json_loads(out, 0, &err);
    REQUIRE(v && json_is_array(v) && json_array_size(v) == 1);
    json_t *o = json_array_get(v, 0);
    CHECK_INT(json_integer_value(json_object_get(o, "id")), 12);
    CHECK(!strcmp(json_string_value(json_object_get(o, "name")), "a?b?"));
    CHECK(!strcmp(json_string_value(json_object_get(o, "owner")), "alice"));
    CHECK(!strcmp(json_string_value(json_object_get(o, "state")), "failed"));
    CHECK_INT(json_integer_value(json_object_get(o, "priority")), -5);
    CHECK_INT(json_integer_value(json_object_get(o, "images_done")), 3);
    CHECK_INT(json_integer_value(json_object_get(o, "images_failed")), 1);
    CHECK_INT(json_integer_value(json_object_get(o, "images_total")), 10);
    CHECK_INT(json_integer_value(json_object_get(o, "tiles_done")), 120);
    CHECK_INT(json_integer_value(json_object_get(o, "tiles_total")), 400);
    CHECK(json_is_null(json_object_get(o, "eta_s")));
    CHECK(!strcmp(json_string_value(json_object_get(o, "submitted")), "2023-11-14T22:13:20Z"));
    CHECK_INT(json_integer_value(json_object_get(o, "tile")), 64);
    CHECK_INT(json_object_size(o), 13);
    json_decref(v);
    free(out);
}

TEST_NO_LEAK(worker_and_image_json)
{
    struct msg_worker w = {S("w"), 4, PROTO_WORKER_IDLE, 0, 250, 12};
    json_t *o = jobview_worker_json(&w);
    CHECK(json_is_null(json_object_get(o, "job")));
    CHECK_NEAR(json_real_value(json_object_get(o, "tiles_per_s")), 2.5, 1e-9);
    CHECK(!strcmp(json_string_value(json_object_get(o, "state")), "idle"));
    CHECK_INT(json_integer_value(json_object_get(o, "heard_ms")), 12);
    json_decref(o);
    struct msg_image im = {S("x.png"), PROTO_IMAGE_WRITTEN, 99};
    o = jobview_image_json(&im);
    CHECK(!strcmp(json_string_value(json_object_get(o, "state")), "written"));
    CHECK_INT(json_integer_value(json_object_get(o, "size")), 99);
    json_decref(o);
}

TEST_MAIN(RUN(clean_keeps_utf8_and_replaces_control_characters);
          RUN(clean_replaces_every_byte_that_is_not_utf8);
          RUN(clean_cuts_at_a_character_and_always_terminates);
          RUN(words_for_every_state_and_unknown_for_the_rest);
          RUN(times_are_iso8601_utc_and_durations_short); RUN(jobs_table_lines_up_its_columns);
          RUN(jobs_table_cuts_long_names_and_cleans_them); RUN(an_empty_list_is_the_header_alone);
          RUN(workers_table_shows_rates_and_silence);
          RUN(one_job_as_key_value_lines_with_its_images);
          RUN(job_json_has_every_field_and_null_for_no_eta); RUN(worker_and_image_json))
