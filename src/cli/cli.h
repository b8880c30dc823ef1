/* cli.h - what every `prism` subcommand shares (cli.c): exit statuses, the
 * one message prefix, and a table-driven option parser over GNU getopt_long.
 *
 * A subcommand declares its options as a table, one line per option:
 *
 *     cli_option options[] = {
 *         CLI_STRING("output", 'o', "FILE", &out, "output image"),
 *         CLI_INT("spp", 's', "N", &opt.spp, 1, 65536, "samples per pixel (default 1)"),
 *         CLI_FLAG("compat", 0, &opt.compat, "reproduce the course renderer"),
 *         CLI_POSITIVE("radius", 0, "R", &opt.radius, "gather radius (> 0)"),
 *         CLI_END
 *     };
 *
 * and cli_parse() accepts --name=value, --name value, -x value, -xvalue,
 * unambiguous prefixes of long names, `--` ending the options, options and
 * operands in any order; it checks every value against its range and prints
 * `prism CMD --help` from the same table, so an option is one line to add. */
#ifndef PRISM_CLI_H
#define PRISM_CLI_H

#include <stddef.h>

#include "prism.h"

/* Exit statuses, the same for every subcommand. */
enum {
    CLI_EXIT_OK = 0,
    CLI_EXIT_FAILURE = 1,      /* the machine failed: disk full, out of memory, a write error */
    CLI_EXIT_USAGE = 2,        /* bad options or bad input: the user can fix it */
    CLI_EXIT_INTERRUPTED = 130 /* SIGINT/SIGTERM (128 + SIGINT, as shells report it) */
};

/* Sentinel for cli_parse(): the arguments were fine, go on. */
#define CLI_CONTINUE (-1)

/* Every message starts with this; one message is one line. */
#define CLI_PREFIX "prism: "

/* "prism: <message>\n" on stderr. */
void cli_error(const char *fmt, ...) __attribute__((format(printf, 1, 2)));
/* "prism: warning: <message>\n" on stderr. */
void cli_warn(const char *fmt, ...) __attribute__((format(printf, 1, 2)));
/* A library error as one line: "prism: FILE:LINE:COL: message". */
void cli_report(const prism_error *err);
/* The exit status for a failed library call: 130 interrupted, 1 for memory
 * and for I/O while writing (writing != 0), 2 otherwise (reading bad or
 * missing input is the user's to fix). */
int cli_exit_status(prism_status st, int writing);

typedef enum {
    CLI_OPT_FLAG,   /* no value; sets *(int *)target = 1 */
    CLI_OPT_INT,    /* *(int *)target, whole number in [lo, hi] */
    CLI_OPT_LONG,   /* *(long *)target, whole number in [lo, hi] */
    CLI_OPT_DOUBLE, /* *(double *)target, finite number in [lo, hi] */
    CLI_OPT_POSITIVE, /* *(double *)target, finite number > 0 */
    CLI_OPT_STRING, /* *(const char **)target = the value */
    CLI_OPT_CUSTOM  /* parse(value, target) returns 0, or -1 with *why set */
} cli_option_kind;

typedef int (*cli_parse_fn)(const char *value, void *target, const char **why);

typedef struct {
    const char *name;  /* long name, without "--"; NULL ends a table */
    int short_name;    /* a letter, or 0 */
    const char *arg;   /* the value's placeholder in help ("N"); NULL for a flag */
    const char *help;  /* one line for --help */
    cli_option_kind kind;
    void *target;
    double lo, hi;     /* CLI_OPT_INT, CLI_OPT_DOUBLE */
    cli_parse_fn parse; /* CLI_OPT_CUSTOM */
} cli_option;

#define CLI_FLAG(name, sh, target, help) {name, sh, NULL, help, CLI_OPT_FLAG, target, 0, 0, NULL}
#define CLI_INT(name, sh, arg, target, lo, hi, help) {name, sh, arg, help, CLI_OPT_INT, target, lo, hi, NULL}
#define CLI_LONG(name, sh, arg, target, lo, hi, help) {name, sh, arg, help, CLI_OPT_LONG, target, lo, hi, NULL}
#define CLI_DOUBLE(name, sh, arg, target, lo, hi, help) {name, sh, arg, help, CLI_OPT_DOUBLE, target, lo, hi, NULL}
#define CLI_POSITIVE(name, sh, arg, target, help) {name, sh, arg, help, CLI_OPT_POSITIVE, target, 0, 0, NULL}
#define CLI_STRING(name, sh, arg, target, help) {name, sh, arg, help, CLI_OPT_STRING, target, 0, 0, NULL}
#define CLI_CUSTOM(name, sh, arg, target, fn, help) {name, sh, arg, help, CLI_OPT_CUSTOM, target, 0, 0, fn}
#define CLI_END {NULL, 0, NULL, NULL, CLI_OPT_FLAG, NULL, 0, 0, NULL}

typedef struct {
    const char *name;     /* "render" */
    const char *operands; /* the synopsis after the options, "[SCENE]" */
    const char *summary;  /* one line: what the command does (also in `prism --help`) */
    const char *details;  /* more lines after the options, or NULL */
    const cli_option *options; /* ends with CLI_END; --help/-h is added by cli_parse */
    int min_operands, max_operands;
} cli_command;

/* Parses argv[1..argc) (argv[0] is the command's name) by cmd's table.
 * Returns CLI_CONTINUE with the operands in argv[*first..argc) (getopt_long
 * moves them to the end, keeping their order), or an exit status to return
 * at once: 0 after --help, 2 after a usage error (one line printed). */
int cli_parse(const cli_command *cmd, int argc, char **argv, int *first);

/* `prism CMD --help` on out. */
void cli_print_help(const cli_command *cmd, void *out /* FILE * */);

/* A usage error: "prism: <message> (try 'prism CMD --help')"; returns 2. */
int cli_usage_error(const cli_command *cmd, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

/* Parsers for CLI_CUSTOM: "X,Y,Z" into double[3]; "X0,Y0,X1,Y1" into int[4];
 * a size in bytes ("4G", "512M", "1.5G", "65536"; K M G T are powers of
 * 1024, an optional B or iB may follow) into size_t, at least 1. */
int cli_parse_vec3(const char *value, void *target, const char **why);
int cli_parse_int4(const char *value, void *target, const char **why);
int cli_parse_size(const char *value, void *target, const char **why);

#endif
