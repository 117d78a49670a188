#include "cli_main.h"
int main(int argc, char** argv) { return meshmark_cli_main(argc, argv); }
