/* main.c - the `prism` command: the table of subcommands and dispatch.
 * A client of include/prism.h only. Each subcommand parses its own options
 * with cli_parse() (cli.h) and returns the exit status: 0 success, 1 failure
 * of the machine (disk full, out of memory), 2 usage or bad input, 130
 * interrupted. A new subcommand is one line in the table below. */
#include <signal.h>
#include <stdio.h>
#include <string.h>

#include "cli.h"
#include "commands.h"
#include "heap.h"
#include "prism.h"

typedef struct {
    const char *name;
    int (*run)(int argc, char **argv);
    const char *summary; /* one line for `prism --help` */
} command;

static const command commands[] = {
    {"render", cmd_render, "render a scene (.ray, .ply, .obj) or the built-in one to an image"},
    {"info", cmd_info, "describe a scene or mesh: objects, triangles, lights, bounds, BVH, cost"},
    {"trace-rays", cmd_trace_rays, "trace a ray-set file against a mesh and time it (benchmarks)"},
    {"merge", cmd_merge, "join the .pfm parts of region renders into one image"},
    {"trace-pixel", cmd_trace_pixel, "print the ray tree of one pixel sample: why it has its colour"},
    {"serve", cmd_serve, "serve the inspector's page: the render, and any pixel's rays in 3D"},
};

static void print_overview(FILE *out)
{
    fputs("usage: prism COMMAND [OPTION]... [ARG]...\n"
          "       prism                 (renders the built-in scene to prism.png)\n"
          "       prism --help | --version\n"
          "\nCommands:\n",
          out);
    for (size_t i = 0; i < sizeof commands / sizeof commands[0]; i++)
        fprintf(out, "  %-12s %s\n", commands[i].name, commands[i].summary);
    fputs("\n'prism COMMAND --help' lists a command's options.\n"
          "Exit status: 0 success, 1 the machine failed (disk full, out of memory),\n"
          "2 bad options or bad input, 130 interrupted.\n",
          out);
}

static const command *find_command(const char *name)
{
    for (size_t i = 0; i < sizeof commands / sizeof commands[0]; i++)
        if (!strcmp(commands[i].name, name))
            return &commands[i];
    return NULL;
}

int main(int argc, char **argv)
{
    cli_heap_setup();
    /* A file-size limit (ulimit -f) must end in a clean error (EFBIG) that
     * removes the temporary file, not a kill by SIGXFSZ that leaves it. */
    signal(SIGXFSZ, SIG_IGN);
    /* A closed pipe on -o - is a write error (EPIPE) to report, not a silent death. */
    signal(SIGPIPE, SIG_IGN);

    /* No arguments: do something useful, render the built-in scene. */
    if (argc < 2)
        return cmd_render(1, (char *[]){"render", NULL});
    const char *name = argv[1];
    if (!strcmp(name, "--help") || !strcmp(name, "-h")) {
        print_overview(stdout);
        return CLI_EXIT_OK;
    }
    if (!strcmp(name, "--version") || !strcmp(name, "-V")) {
        printf("prism %s\n", prism_version());
        return CLI_EXIT_OK;
    }
    if (!strcmp(name, "help")) {
        if (argc < 3) {
            print_overview(stdout);
            return CLI_EXIT_OK;
        }
        const command *c = find_command(argv[2]);
        if (!c)
            return cli_usage_error(NULL, "unknown command '%s'", argv[2]);
        return c->run(2, (char *[]){(char *)c->name, "--help", NULL});
    }
    const command *c = find_command(name);
    if (c)
        return c->run(argc - 1, argv + 1);
    if (name[0] == '-')
        return cli_usage_error(NULL, "'%s' before a command; options follow the command, as in 'prism render %s'",
                               name, name);
    return cli_usage_error(NULL, "unknown command '%s'", name);
}
