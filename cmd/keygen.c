/* cmd/keygen.c: tessera keygen: CURVE key pairs for coordinators and workers. */
#include <stdio.h>
#include <string.h>

#include "cmd/cmd.h"
#include "proto/security.h"

static void s_help(FILE *f)
{
    fprintf(f,
            "usage: tessera keygen NAME\n"
            "\n"
            "Makes a CURVE key pair: NAME.key (the pair, mode 0600: keep it secret) and\n"
            "NAME.pub (the public key, to hand out). Never overwrites an existing file.\n"
            "\n"
            "A farm over TCP with keys:\n"
            "  tessera keygen coord; tessera keygen w1      (and w2, ... one per worker)\n"
            "  cat w1.pub w2.pub > workers.allow\n"
            "  tessera coordinator --bind tcp://*:5555 --key coord.key --allow workers.allow ...\n"
            "  tessera worker --connect tcp://HOST:5555 --key w1.key --server-key coord.pub\n"
            "The coordinator lets in only workers whose public key is on the allow-list; a\n"
            "worker talks only to the coordinator holding the secret half of --server-key.\n"
            "All traffic is encrypted.\n");
}

int cmd_keygen(int argc, char **argv)
{
    if (argc == 2 && (!strcmp(argv[1], "--help") || !strcmp(argv[1], "-h"))) {
        s_help(stdout);
        return 0;
    }
    if (argc != 2 || argv[1][0] == '-' || !argv[1][0]) {
        fprintf(stderr, "tessera keygen: give one NAME (see tessera keygen --help)\n");
        return 2;
    }
    struct security_keypair kp;
    struct diag d;
    diag_clear(&d);
    if (security_keygen(argv[1], &kp, &d) != 0) {
        char line[DIAG_FILE_MAX + DIAG_MSG_MAX + 16];
        diag_format(&d, line, sizeof line);
        fprintf(stderr, "tessera keygen: %s\n", line);
        return diag_exit_status(d.code);
    }
    printf("%s.key: key pair (secret)\n%s.pub: public key %s\n", argv[1], argv[1], kp.pub);
    return 0;
}
