/* commands.h - the `prism` subcommands (cmd_*.c, merge.c). Each takes
 * argv[0] = its own name and returns the exit status (cli.h): 0 success,
 * 1 failure of the machine, 2 usage or bad input, 130 interrupted. */
#ifndef PRISM_CLI_COMMANDS_H
#define PRISM_CLI_COMMANDS_H

/* prism render [OPTION]... [SCENE] */
int cmd_render(int argc, char **argv);
/* prism trace-rays [OPTION]... MESH RAYS -o OUT */
int cmd_trace_rays(int argc, char **argv);
/* prism info [OPTION]... SCENE|MESH */
int cmd_info(int argc, char **argv);
/* prism merge PART.pfm... -o FILE (merge.c) */
int cmd_merge(int argc, char **argv);

/* prism trace-pixel [OPTION]... SCENE X Y (cmd_trace_pixel.c) */
int cmd_trace_pixel(int argc, char **argv);
/* prism serve [OPTION]... SCENE (cmd_serve.c) */
int cmd_serve(int argc, char **argv);

#endif
