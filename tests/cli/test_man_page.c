/* test_man_page.c - docs/prism.1 against the program (issue 22): for each
 * command, the options its --help lists (long and short names) are exactly
 * the options its section of the man page describes (the .TP entries under
 * its .SS heading), the commands of `prism --help` are the man page's
 * sections, and groff formats the page without a warning. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

enum { MAX_OPTS = 64 };
#define NAME_CHARS "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789-"

typedef struct {
    char names[MAX_OPTS][40]; /* "--width", "-w" */
    int n;
} name_set;

static void add(name_set *s, const char *name)
{
    for (int i = 0; i < s->n; i++)
        if (!strcmp(s->names[i], name))
            return;
    if (s->n < MAX_OPTS)
        snprintf(s->names[s->n++], sizeof s->names[0], "%s", name);
}

static int has(const name_set *s, const char *name)
{
    for (int i = 0; i < s->n; i++)
        if (!strcmp(s->names[i], name))
            return 1;
    return 0;
}

/* The man page's text with roff's "\-" as "-". */
static char *read_man(void)
{
    FILE *fp = fopen(PRISM_SOURCE_DIR "/docs/prism.1", "rb");
    assert_non_null(fp);
    static char buf[1 << 17];
    size_t n = fread(buf, 1, sizeof buf - 1, fp);
    fclose(fp);
    buf[n] = 0;
    char *w = buf;
    for (const char *r = buf; *r; r++) {
        if (r[0] == '\\' && r[1] == '-')
            r++;
        *w++ = *r;
    }
    *w = 0;
    return buf;
}

/* Options named at the start of a help line: "  -w, --width=W  ..." or "      --json ...". */
static void help_options(const char *command, name_set *out)
{
    char cmd[600];
    snprintf(cmd, sizeof cmd, "%s %s --help", PRISM_BIN, command);
    FILE *p = popen(cmd, "r");
    assert_non_null(p);
    char line[512];
    int in_options = 0;
    while (fgets(line, sizeof line, p)) {
        if (!strncmp(line, "Options:", 8)) {
            in_options = 1;
            continue;
        }
        if (!in_options || strncmp(line, "  ", 2) != 0)
            continue;
        const char *s = line + 2;
        if (s[0] == '-' && s[1] != '-' && s[1] != ' ') {
            char sh[3] = {'-', s[1], 0};
            add(out, sh);
        }
        const char *l = strstr(line, "--");
        if (l && l < line + 12) {
            char name[40];
            size_t k = strspn(l + 2, NAME_CHARS);
            snprintf(name, sizeof name, "--%.*s", (int)k, l + 2);
            add(out, name);
        }
    }
    assert_int_equal(pclose(p), 0);
}

/* Options of the man page's ".SS "prism COMMAND"" section: the line after each .TP. */
static void man_options(const char *man, const char *command, name_set *out)
{
    char heading[80];
    snprintf(heading, sizeof heading, ".SS \"prism %s\"\n", command);
    const char *at = strstr(man, heading);
    if (!at)
        print_error("docs/prism.1 has no section %s", heading);
    assert_non_null(at);
    at += strlen(heading);
    const char *end = strstr(at, "\n.S");
    if (!end)
        end = at + strlen(at);
    for (const char *tp = strstr(at, "\n.TP\n"); tp && tp < end; tp = strstr(tp + 1, "\n.TP\n")) {
        const char *line = tp + 5;
        const char *eol = strchr(line, '\n');
        if (strncmp(line, ".B -", 4) && strncmp(line, ".BR -", 5))
            continue; /* a format or a file, not an option */
        for (const char *s = line; s < eol; s++) {
            if (s[0] != '-' || (s > line && s[-1] == '-'))
                continue;
            size_t k = strspn(s + 1 + (s[1] == '-'), NAME_CHARS);
            if (k == 0)
                continue;
            char name[40];
            snprintf(name, sizeof name, "%.*s", (int)(k + 1 + (s[1] == '-')), s);
            if (s[1] != '-' && k != 1)
                continue;
            add(out, name);
            s += k;
        }
    }
}

static const char *const commands[] = {"render", "info", "trace-rays", "merge", "trace-pixel", "serve"};

static void test_every_option_of_help_is_in_the_man_page_and_back(void **state)
{
    (void)state;
    const char *man = read_man();
    int total = 0;
    for (size_t c = 0; c < sizeof commands / sizeof commands[0]; c++) {
        name_set help = {.n = 0}, page = {.n = 0};
        help_options(commands[c], &help);
        man_options(man, commands[c], &page);
        assert_true(help.n >= 2); /* at least --help and its -h */
        int missing = 0;
        for (int i = 0; i < help.n; i++)
            if (!has(&page, help.names[i])) {
                print_error("prism %s --help lists %s; docs/prism.1 does not describe it\n", commands[c],
                            help.names[i]);
                missing++;
            }
        for (int i = 0; i < page.n; i++)
            if (!has(&help, page.names[i])) {
                print_error("docs/prism.1 describes %s for prism %s; its --help does not list it\n",
                            page.names[i], commands[c]);
                missing++;
            }
        assert_int_equal(missing, 0);
        total += help.n;
    }
    print_message("%d option names of 6 commands agree\n", total);
}

static void test_commands_of_help_are_the_man_pages_sections(void **state)
{
    (void)state;
    const char *man = read_man();
    char cmd[600];
    snprintf(cmd, sizeof cmd, "%s --help", PRISM_BIN);
    FILE *p = popen(cmd, "r");
    assert_non_null(p);
    char line[512];
    int in_commands = 0, n = 0;
    while (fgets(line, sizeof line, p)) {
        if (!strncmp(line, "Commands:", 9)) {
            in_commands = 1;
            continue;
        }
        if (!in_commands || strncmp(line, "  ", 2) != 0)
            continue;
        char name[64], heading[100];
        if (sscanf(line, " %63s", name) != 1)
            continue;
        snprintf(heading, sizeof heading, ".SS \"prism %s\"", name);
        if (!strstr(man, heading))
            print_error("command %s has no section in docs/prism.1\n", name);
        assert_non_null(strstr(man, heading));
        n++;
    }
    pclose(p);
    assert_int_equal(n, (int)(sizeof commands / sizeof commands[0]));
    static const char *const sections[] = {".SH NAME", ".SH SYNOPSIS", ".SH DESCRIPTION", ".SH EXIT STATUS",
                                           ".SH FILES", ".SH EXAMPLES"};
    for (size_t i = 0; i < sizeof sections / sizeof sections[0]; i++)
        assert_non_null(strstr(man, sections[i]));
}

static void test_groff_formats_the_page_without_warnings(void **state)
{
    (void)state;
    if (system("command -v groff >/dev/null 2>&1") != 0) {
        print_message("groff is not installed: skipped\n");
        return;
    }
    FILE *p = popen("groff -man -ww -z " PRISM_SOURCE_DIR "/docs/prism.1 2>&1", "r");
    assert_non_null(p);
    char out[4096];
    size_t n = fread(out, 1, sizeof out - 1, p);
    out[n] = 0;
    assert_int_equal(pclose(p), 0);
    if (n)
        print_error("groff: %s", out);
    assert_int_equal(n, 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_every_option_of_help_is_in_the_man_page_and_back),
        cmocka_unit_test(test_commands_of_help_are_the_man_pages_sections),
        cmocka_unit_test(test_groff_formats_the_page_without_warnings),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
