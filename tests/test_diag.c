/* tests/test_diag.c: the diagnostic record: first error wins, diag_set returns its code,
 * messages stay one line and are truncated safely, the three diag_format forms, and the
 * code table's text and exit statuses (including codes not in the table). */
#include "base/diag.h"
#include "tests/test.h"

TEST(diag_clear_resets_to_no_error)
{
    struct diag d;
    memset(&d, 'x', sizeof d);
    d.code = DIAG_EIO;
    d.line = 9;
    diag_clear(&d);
    CHECK_INT(d.code, DIAG_OK);
    CHECK_INT(d.line, 0);
    CHECK(d.file[0] == '\0');
    CHECK(d.msg[0] == '\0');
}

TEST(diag_set_records_error_and_returns_code)
{
    struct diag d;
    diag_clear(&d);
    CHECK_INT(diag_set(&d, DIAG_EINPUT, "scene.xml", 42, "Material %d is not defined", 7),
              DIAG_EINPUT);
    CHECK_INT(d.code, DIAG_EINPUT);
    CHECK_INT(d.line, 42);
    CHECK(strcmp(d.file, "scene.xml") == 0);
    CHECK(strcmp(d.msg, "Material 7 is not defined") == 0);
    /* a NULL file is "" */
    diag_clear(&d);
    CHECK_INT(diag_set(&d, DIAG_EIO, NULL, 0, "disk %s", "full"), DIAG_EIO);
    CHECK(d.file[0] == '\0');
    CHECK(strcmp(d.msg, "disk full") == 0);
    /* no record at all: still returns the code */
    CHECK_INT(diag_set(NULL, DIAG_ELIMIT, "f", 1, "m"), DIAG_ELIMIT);
}

TEST(diag_set_first_error_wins)
{
    struct diag d;
    diag_clear(&d);
    diag_set(&d, DIAG_ELIMIT, "inner.ply", 3, "too many vertices");
    /* an outer caller adding context: ignored, but its own code is still returned */
    CHECK_INT(diag_set(&d, DIAG_EIO, "outer.xml", 10, "cannot load mesh"), DIAG_EIO);
    CHECK_INT(d.code, DIAG_ELIMIT);
    CHECK_INT(d.line, 3);
    CHECK(strcmp(d.file, "inner.ply") == 0);
    CHECK(strcmp(d.msg, "too many vertices") == 0);
    /* after a clear the next error is recorded again */
    diag_clear(&d);
    diag_set(&d, DIAG_EIO, "outer.xml", 10, "cannot load mesh");
    CHECK_INT(d.code, DIAG_EIO);
    CHECK(strcmp(d.msg, "cannot load mesh") == 0);
}

TEST(diag_set_message_is_one_line)
{
    struct diag d;
    diag_clear(&d);
    diag_set(&d, DIAG_EINPUT, "x.xml", 2, "bad value '%s'", "1\n2\r\n3\t4");
    CHECK(strchr(d.msg, '\n') == NULL);
    CHECK(strchr(d.msg, '\r') == NULL);
    CHECK(strcmp(d.msg, "bad value '1 2  3 4'") == 0);
    char buf[256];
    diag_format(&d, buf, sizeof buf);
    CHECK(strchr(buf, '\n') == NULL);
}

TEST(diag_set_truncates_long_message_and_file)
{
    char longmsg[DIAG_MSG_MAX * 2], longfile[DIAG_FILE_MAX * 2];
    memset(longmsg, 'm', sizeof longmsg - 1);
    longmsg[sizeof longmsg - 1] = '\0';
    memset(longfile, 'f', sizeof longfile - 1);
    longfile[sizeof longfile - 1] = '\0';
    struct diag d;
    diag_clear(&d);
    diag_set(&d, DIAG_EINPUT, longfile, 1, "%s", longmsg);
    CHECK_INT(strlen(d.msg), DIAG_MSG_MAX - 1);
    CHECK_INT(strlen(d.file), DIAG_FILE_MAX - 1);
}

TEST(diag_format_forms)
{
    struct diag d;
    char buf[256];
    diag_clear(&d);
    diag_set(&d, DIAG_EINPUT, "f", 3, "m");
    diag_format(&d, buf, sizeof buf);
    CHECK(strcmp(buf, "f:3: m") == 0);
    diag_clear(&d);
    diag_set(&d, DIAG_EINPUT, "f", 0, "m");
    diag_format(&d, buf, sizeof buf);
    CHECK(strcmp(buf, "f: m") == 0);
    diag_clear(&d);
    diag_set(&d, DIAG_EINPUT, NULL, 0, "m");
    diag_format(&d, buf, sizeof buf);
    CHECK(strcmp(buf, "m") == 0);
    /* a line without a file has nothing to attach to */
    diag_clear(&d);
    diag_set(&d, DIAG_EINPUT, "", 5, "m");
    diag_format(&d, buf, sizeof buf);
    CHECK(strcmp(buf, "m") == 0);
    /* the message from the header's own example */
    diag_clear(&d);
    diag_set(&d, DIAG_EINPUT, "scenes/x.xml", 42,
             "Material %d referenced by Mesh %d is not defined", 7, 3);
    diag_format(&d, buf, sizeof buf);
    CHECK(strcmp(buf, "scenes/x.xml:42: Material 7 referenced by Mesh 3 is not defined") == 0);
}

TEST(diag_format_always_terminates_short_buffer)
{
    struct diag d;
    diag_clear(&d);
    diag_set(&d, DIAG_EINPUT, "file.xml", 12, "message");
    char buf[8];
    memset(buf, 'Z', sizeof buf);
    diag_format(&d, buf, sizeof buf);
    CHECK(memcmp(buf, "file.xm", 8) == 0); /* 7 characters and the terminator */
    char one[1] = {'Z'};
    diag_format(&d, one, 1);
    CHECK(one[0] == '\0');
    char none[1] = {'Z'};
    diag_format(&d, none, 0); /* n = 0: nothing written */
    CHECK(none[0] == 'Z');
}

TEST(diag_exit_status_per_code)
{
    CHECK_INT(diag_exit_status(DIAG_OK), 0);
    CHECK_INT(diag_exit_status(DIAG_EINPUT), 2);
    CHECK_INT(diag_exit_status(DIAG_EUSAGE), 2);
    CHECK_INT(diag_exit_status(DIAG_ELIMIT), 2);
    CHECK_INT(diag_exit_status(DIAG_ENOENT), 2);
    CHECK_INT(diag_exit_status(DIAG_EIO), 1);
    CHECK_INT(diag_exit_status(DIAG_EINTERNAL), 1);
    /* not in the table: "1 other" */
    CHECK_INT(diag_exit_status(-99), 1);
    CHECK_INT(diag_exit_status(7), 1);
}

TEST(diag_strerror_known_and_unknown_codes)
{
    CHECK(strcmp(diag_strerror(DIAG_OK), "success") == 0);
    CHECK(strcmp(diag_strerror(DIAG_EINPUT), "malformed input") == 0);
    CHECK(strcmp(diag_strerror(DIAG_ENOENT), "no such file") == 0);
    CHECK(strcmp(diag_strerror(DIAG_ELIMIT), "input exceeds a limit") == 0);
    CHECK(strcmp(diag_strerror(DIAG_EUSAGE), "bad usage") == 0);
    CHECK(strcmp(diag_strerror(DIAG_EIO), "input/output error") == 0);
    CHECK(strcmp(diag_strerror(DIAG_EINTERNAL), "internal error") == 0);
    CHECK(strcmp(diag_strerror(-99), "unknown error") == 0);
    CHECK(strcmp(diag_strerror(1), "unknown error") == 0);
    CHECK(strcmp(diag_strerror(DIAG_EAUTH), "not authorised") == 0);
    CHECK(strcmp(diag_strerror(-8), "unknown error") == 0);
}

TEST_MAIN(RUN(diag_clear_resets_to_no_error); RUN(diag_set_records_error_and_returns_code);
          RUN(diag_set_first_error_wins); RUN(diag_set_message_is_one_line);
          RUN(diag_set_truncates_long_message_and_file); RUN(diag_format_forms);
          RUN(diag_format_always_terminates_short_buffer); RUN(diag_exit_status_per_code);
          RUN(diag_strerror_known_and_unknown_codes))
