/* trace_main.c - a stand-in `prism` for bench/run.sh when the real CLI does
 * not build: dispatches trace-rays and info to src/cli's commands. */
#include <stdio.h>
#include <string.h>

#include "commands.h"

int main(int argc, char **argv)
{
    if (argc > 1 && !strcmp(argv[1], "trace-rays"))
        return cmd_trace_rays(argc - 1, argv + 1);
    if (argc > 1 && !strcmp(argv[1], "info"))
        return cmd_info(argc - 1, argv + 1);
    fprintf(stderr, "usage: prism-bench trace-rays|info ...\n");
    return 2;
}
