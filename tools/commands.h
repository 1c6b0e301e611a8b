/* The subcommands of `w3dc`: COMMAND(name, summary) for each, implemented as
 * `int w3dc_cmd_<name>(int argc, char **argv)` (argv[0] is the subcommand)
 * returning the process exit code: 0 ok, 1 the input is bad, 2 usage. */
#ifndef W3DC_COMMANDS_H
#define W3DC_COMMANDS_H

#define W3DC_COMMANDS(COMMAND)                                                \
    COMMAND(version, "print the version of w3dc and of its stream formats")

#define COMMAND(name, summary) int w3dc_cmd_##name(int argc, char **argv);
W3DC_COMMANDS(COMMAND)
#undef COMMAND

#endif
