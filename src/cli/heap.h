/* heap.h - how the prism command's process takes its memory from the system. */
#ifndef PRISM_CLI_HEAP_H
#define PRISM_CLI_HEAP_H

/* Called first in main: the heap grows in large steps on 2 MiB pages and
 * keeps what is freed for the next block (docs/performance.md, "Course
 * scenes: many meshes (session 8)"). Advice only: where the system says no,
 * nothing changes but the speed. */
void cli_heap_setup(void);

#endif
