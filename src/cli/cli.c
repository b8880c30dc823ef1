/* cli.c - messages, exit statuses and the table-driven option parser shared
 * by every `prism` subcommand (cli.h). The parser is GNU getopt_long with
 * its own messages (opterr = 0), so that every error is one line with the
 * program's one prefix and a pointer to the command's --help. */
#include "cli.h"

#include <errno.h>
#include <getopt.h>
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

void cli_error(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fputs(CLI_PREFIX, stderr);
    vfprintf(stderr, fmt, ap);
    fputc('\n', stderr);
    va_end(ap);
}

void cli_warn(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fputs(CLI_PREFIX "warning: ", stderr);
    vfprintf(stderr, fmt, ap);
    fputc('\n', stderr);
    va_end(ap);
}

void cli_report(const prism_error *err)
{
    char msg[1200];
    prism_error_format(err, msg, sizeof msg);
    /* A library message is one line; a newline inside would break that promise. */
    for (char *c = msg; *c; c++)
        if (*c == '\n')
            *c = ' ';
    if (err->code == PRISM_ERR_LIMIT)
        cli_error("%s (raise it with --memory-limit)", msg);
    else
        cli_error("%s", msg);
}

int cli_exit_status(prism_status st, int writing)
{
    switch (st) {
    case PRISM_OK:
        return CLI_EXIT_OK;
    case PRISM_ERR_INTERRUPTED:
        return CLI_EXIT_INTERRUPTED;
    case PRISM_ERR_NOMEM:
        return CLI_EXIT_FAILURE;
    case PRISM_ERR_IO:
        return writing ? CLI_EXIT_FAILURE : CLI_EXIT_USAGE;
    default:
        return CLI_EXIT_USAGE;
    }
}

int cli_usage_error(const cli_command *cmd, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fputs(CLI_PREFIX, stderr);
    vfprintf(stderr, fmt, ap);
    if (cmd)
        fprintf(stderr, " (try 'prism %s --help')\n", cmd->name);
    else
        fputs(" (try 'prism --help')\n", stderr);
    va_end(ap);
    return CLI_EXIT_USAGE;
}

static size_t option_count(const cli_option *o)
{
    size_t n = 0;
    while (o[n].name)
        n++;
    return n;
}

/* The option's spelling as the user typed it, up to any '='. */
static void typed_name(const char *arg, char *buf, size_t size)
{
    size_t n = strcspn(arg, "=");
    snprintf(buf, size, "%.*s", (int)n, arg);
}

static int parse_whole(const char *s, double lo, double hi, long *out)
{
    char *end;
    errno = 0;
    long v = strtol(s, &end, 10);
    if (errno || end == s || *end || (double)v < lo || (double)v > hi)
        return -1;
    *out = v;
    return 0;
}

static int parse_real(const char *s, double lo, double hi, double *out)
{
    char *end;
    errno = 0;
    double v = strtod(s, &end);
    if (end == s || *end || !isfinite(v) || !(v >= lo && v <= hi))
        return -1;
    *out = v;
    return 0;
}

static int apply(const cli_command *cmd, const cli_option *o, const char *value)
{
    const char *why = NULL;
    switch (o->kind) {
    case CLI_OPT_FLAG:
        *(int *)o->target = 1;
        return 0;
    case CLI_OPT_STRING:
        *(const char **)o->target = value;
        return 0;
    case CLI_OPT_INT:
    case CLI_OPT_LONG: {
        long v;
        if (parse_whole(value, o->lo, o->hi, &v) == 0) {
            if (o->kind == CLI_OPT_INT)
                *(int *)o->target = (int)v;
            else
                *(long *)o->target = v;
            return 0;
        }
        return cli_usage_error(cmd, "--%s wants a whole number in %.0f..%.0f, not '%s'", o->name, o->lo, o->hi,
                               value);
    }
    case CLI_OPT_POSITIVE:
        if (parse_real(value, 0, HUGE_VAL, o->target) == 0 && *(double *)o->target > 0)
            return 0;
        return cli_usage_error(cmd, "--%s wants a number > 0, not '%s'", o->name, value);
    case CLI_OPT_DOUBLE:
        if (parse_real(value, o->lo, o->hi, o->target) == 0)
            return 0;
        return cli_usage_error(cmd, "--%s wants a number in %g..%g, not '%s'", o->name, o->lo, o->hi, value);
    case CLI_OPT_CUSTOM:
        if (o->parse(value, o->target, &why) == 0)
            return 0;
        return cli_usage_error(cmd, "--%s wants %s, not '%s'", o->name, why ? why : o->arg, value);
    }
    return 0;
}

/* Long option names starting with prefix, for the "ambiguous" message. */
static int matching_names(const cli_option *opts, const char *prefix, char *buf, size_t size)
{
    size_t len = strlen(prefix), used = 0;
    int n = 0;
    buf[0] = 0;
    for (const cli_option *o = opts; o->name; o++) {
        if (strncmp(o->name, prefix, len) != 0)
            continue;
        int k = snprintf(buf + used, size - used, "%s--%s", n ? ", " : "", o->name);
        if (k > 0 && (size_t)k < size - used)
            used += (size_t)k;
        n++;
    }
    return n;
}

enum { LONG_BASE = 256, HELP_VAL = LONG_BASE - 1 };

int cli_parse(const cli_command *cmd, int argc, char **argv, int *first)
{
    size_t n = option_count(cmd->options);
    struct option *longs = calloc(n + 2, sizeof *longs);
    char *shorts = malloc(2 * n + 4);
    if (!longs || !shorts) {
        free(longs);
        free(shorts);
        cli_error("out of memory");
        return CLI_EXIT_FAILURE;
    }
    size_t k = 0;
    shorts[k++] = ':'; /* report a missing value as ':' rather than '?' */
    for (size_t i = 0; i < n; i++) {
        const cli_option *o = &cmd->options[i];
        longs[i].name = o->name;
        longs[i].has_arg = o->kind == CLI_OPT_FLAG ? no_argument : required_argument;
        longs[i].val = LONG_BASE + (int)i;
        if (o->short_name) {
            shorts[k++] = (char)o->short_name;
            if (o->kind != CLI_OPT_FLAG)
                shorts[k++] = ':';
        }
    }
    longs[n].name = "help";
    longs[n].val = HELP_VAL;
    shorts[k++] = 'h';
    shorts[k] = 0;

    int status = CLI_CONTINUE;
    opterr = 0;
    optind = 0; /* glibc: 0 re-initialises fully, so a second parse in one process starts afresh */
    int c;
    while (status == CLI_CONTINUE && (c = getopt_long(argc, argv, shorts, longs, NULL)) != -1) {
        const char *typed = argv[optind - 1 < argc ? optind - 1 : argc - 1];
        char name[128];
        typed_name(typed, name, sizeof name);
        if (c == 'h' || c == HELP_VAL) {
            cli_print_help(cmd, stdout);
            status = CLI_EXIT_OK;
        } else if (c == ':') {
            status = cli_usage_error(cmd, "option '%s' needs a value", name);
        } else if (c == '?') {
            char list[512];
            if (optopt >= LONG_BASE)
                status = cli_usage_error(cmd, "option '--%s' takes no value", cmd->options[optopt - LONG_BASE].name);
            else if (optopt)
                status = cli_usage_error(cmd, "unknown option '-%c'", optopt);
            else if (!strncmp(name, "--", 2) && name[2] && matching_names(cmd->options, name + 2, list, sizeof list) > 1)
                status = cli_usage_error(cmd, "option '%s' is ambiguous: %s", name, list);
            else
                status = cli_usage_error(cmd, "unknown option '%s'", name);
        } else {
            const cli_option *o = NULL;
            if (c >= LONG_BASE)
                o = &cmd->options[c - LONG_BASE];
            else
                for (size_t i = 0; i < n && !o; i++)
                    if (cmd->options[i].short_name == c)
                        o = &cmd->options[i];
            if (o) {
                int r = apply(cmd, o, optarg);
                if (r)
                    status = r;
            }
        }
    }
    free(longs);
    free(shorts);
    if (status != CLI_CONTINUE)
        return status;
    int n_operands = argc - optind;
    if (n_operands < cmd->min_operands)
        return cli_usage_error(cmd, "%s needs %s", cmd->name, cmd->operands);
    if (n_operands > cmd->max_operands)
        return cli_usage_error(cmd, "unexpected argument '%s'", argv[optind + cmd->max_operands]);
    *first = optind;
    return CLI_CONTINUE;
}

/* text from the current column (indent) on, broken at spaces before width;
 * continuation lines start at indent. */
static void print_wrapped(FILE *out, const char *text, int indent, int width)
{
    int col = indent;
    while (*text) {
        size_t word = strcspn(text, " ");
        if (col > indent && col + 1 + (int)word > width) {
            fprintf(out, "\n%*s", indent, "");
            col = indent;
        } else if (col > indent) {
            fputc(' ', out);
            col++;
        }
        fprintf(out, "%.*s", (int)word, text);
        col += (int)word;
        text += word;
        while (*text == ' ')
            text++;
    }
    fputc('\n', out);
}

void cli_print_help(const cli_command *cmd, void *out_)
{
    FILE *out = out_;
    fprintf(out, "usage: prism %s [OPTION]...%s%s\n", cmd->name, cmd->operands[0] ? " " : "", cmd->operands);
    print_wrapped(out, cmd->summary, 0, 80);
    fputs("\nOptions:\n", out);
    const int column = 28;
    for (const cli_option *o = cmd->options;; o++) {
        const char *name = o->name ? o->name : "help";
        int sh = o->name ? o->short_name : 'h';
        const char *arg = o->name ? o->arg : NULL;
        const char *help = o->name ? o->help : "show this help and exit";
        char left[160];
        int len = snprintf(left, sizeof left, "  %c%c%s--%s%s%s", sh ? '-' : ' ', sh ? sh : ' ', sh ? ", " : "  ",
                           name, arg ? "=" : "", arg ? arg : "");
        if (len < column - 1)
            fprintf(out, "%-*s", column, left);
        else
            fprintf(out, "%s\n%*s", left, column, "");
        print_wrapped(out, help, column, 80);
        if (!o->name)
            break;
    }
    if (cmd->details)
        fprintf(out, "\n%s", cmd->details);
}

int cli_parse_vec3(const char *value, void *target, const char **why)
{
    double *v = target;
    char *end;
    const char *s = value;
    *why = "three finite numbers X,Y,Z";
    for (int i = 0; i < 3; i++) {
        errno = 0;
        v[i] = strtod(s, &end);
        if (end == s || !isfinite(v[i]) || *end != (i < 2 ? ',' : '\0'))
            return -1;
        s = end + 1;
    }
    return 0;
}

int cli_parse_int4(const char *value, void *target, const char **why)
{
    int *r = target;
    char tail;
    *why = "four whole numbers X0,Y0,X1,Y1";
    return sscanf(value, "%d,%d,%d,%d%c", &r[0], &r[1], &r[2], &r[3], &tail) == 4 ? 0 : -1;
}

int cli_parse_size(const char *value, void *target, const char **why)
{
    *why = "a size in bytes such as 4G, 512M or 65536 (K, M, G, T: powers of 1024)";
    char *end;
    errno = 0;
    double v = strtod(value, &end);
    if (end == value || !isfinite(v) || !(v > 0) || value[0] == '-' || value[0] == '+')
        return -1;
    double scale = 1;
    const char *units = "KMGT";
    const char *u = *end ? strchr(units, *end & ~0x20) : NULL;
    if (u) {
        for (const char *p = units; p <= u; p++)
            scale *= 1024;
        end++;
        if ((*end | 0x20) == 'i')
            end++;
    }
    if ((*end | 0x20) == 'b')
        end++;
    if (*end)
        return -1;
    double bytes = floor(v * scale);
    if (!(bytes >= 1) || bytes >= 18446744073709551615.0 || bytes > (double)SIZE_MAX)
        return -1;
    *(size_t *)target = (size_t)bytes;
    return 0;
}
