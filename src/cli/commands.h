/* commands.h - the `prism` subcommands other than render (cmd_trace_rays.c,
 * cmd_info.c). Each takes argv[0] = its own name and returns the exit status:
 * 0 success, 1 runtime failure, 2 usage or bad input. */
#ifndef PRISM_CLI_COMMANDS_H
#define PRISM_CLI_COMMANDS_H

/* prism trace-rays MESH RAYS -o OUT [--occluded] [--repeat N] [--threads N] [--spatial-splits] */
int cmd_trace_rays(int argc, char **argv);
/* prism info MESH [--spatial-splits] */
int cmd_info(int argc, char **argv);

/* prism trace-pixel [OPTION]... SCENE X Y (cmd_trace_pixel.c) */
int cmd_trace_pixel(int argc, char **argv);
/* prism serve [OPTION]... SCENE (cmd_serve.c) */
int cmd_serve(int argc, char **argv);

#endif
