/* The subcommands of `w3dc`: COMMAND(name, summary) for each, implemented as
 * `int w3dc_cmd_<name>(int argc, char **argv)` (argv[0] is the subcommand)
 * returning the process exit code: 0 ok, 1 the input is bad, 2 usage. */
#ifndef W3DC_COMMANDS_H
#define W3DC_COMMANDS_H

#define W3DC_COMMANDS(COMMAND)                                                \
    COMMAND(version, "print the version of w3dc and of its stream formats")  \
    COMMAND(pack, "convert a model (glTF, FBX, OBJ, ...) into a package")    \
    COMMAND(check, "validate a package and every file it names")             \
    COMMAND(decode, "dump an .s3d, .anm or .bba stream as text")             \
    COMMAND(encode, "encode a mesh (SC3DMC-RAW text) as an .s3d stream")     \
    COMMAND(render, "render a poster of a package (PNG, OSMesa)")            \
    COMMAND(pose, "print the skinned vertices of a shape at time T")        \
    COMMAND(live, "publish a packaged clip to a server as a live stream")

/* The stream dumps of `w3dc decode FILE`, chosen by the file's extension:
 * DECODER(name, ".ext") for each, implemented as
 * `int w3dc_decode_<name>(int argc, char **argv)` with argv[1] the file. */
#define W3DC_DECODERS(DECODER)                                                \
    DECODER(s3d, ".s3d")                                                      \
    DECODER(anm, ".anm")                                                      \
    DECODER(bba, ".bba")

#define COMMAND(name, summary) int w3dc_cmd_##name(int argc, char **argv);
W3DC_COMMANDS(COMMAND)
#undef COMMAND
#define DECODER(name, ext) int w3dc_decode_##name(int argc, char **argv);
W3DC_DECODERS(DECODER)
#undef DECODER

#endif
