/* The meshmark command-line program as a function, so that the executable and
 * the Python package's console script run the same code. */
#ifndef MESHMARK_CLI_MAIN_H
#define MESHMARK_CLI_MAIN_H
#ifdef __cplusplus
extern "C" {
#endif
int meshmark_cli_main(int argc, char** argv);
#ifdef __cplusplus
}
#endif
#endif
