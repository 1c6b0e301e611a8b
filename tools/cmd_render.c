/* w3dc render PACKAGE.json -o OUT.png [...]: a poster of a package, and
 * w3dc render --compare A.png B.png [...]: the golden-image check. */
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "cli.h"
#include "commands.h"
#include "render.h"

static void usage(FILE *out)
{
    fprintf(out,
            "usage: w3dc render PACKAGE.json -o OUT.png [OPTIONS]\n"
            "       w3dc render --compare A.png B.png [--tolerance N] [--max-over F]\n"
            "                   [--diff DIFF.png]\n\n"
            "Renders a poster of the package with OSMesa: the first clip's pose at\n"
            "--time, framed from the bounding box, lit like the viewer.\n\n"
            "  -o, --output FILE   the PNG to write\n"
            "  --size WxH          image size, each side %d..%d (default 512x512)\n"
            "  --time T            seconds into the first clip (default 0)\n"
            "  --yaw DEG           orbit about the up axis (default 30)\n"
            "  --pitch DEG         elevation, -89..89 (default 12)\n"
            "  --fault NAME        render deliberately wrong, for the golden tests:\n"
            "                      no-skinning, flip-v, no-texture, flip-normals\n"
            "  --repeat N          render N times (1..1000) and print the load time, the\n"
            "                      first render's and the median of the others (wall\n"
            "                      and CPU) to stderr (benchmarks)\n\n"
            "--compare tells whether B matches A: it fails (exit 1) when more than the\n"
            "fraction F (default 0.002) of the pixels differ by more than N (default 24)\n"
            "in some channel; --diff writes the differences (red: over N).\n",
            W3DC_RENDER_MIN_SIZE, W3DC_RENDER_MAX_SIZE);
}

static const struct {
    const char *name;
    unsigned bit;
} faults[] = {
    {"no-skinning", W3DC_RENDER_FAULT_NO_SKINNING},
    {"flip-v", W3DC_RENDER_FAULT_FLIP_V},
    {"no-texture", W3DC_RENDER_FAULT_NO_TEXTURE},
    {"flip-normals", W3DC_RENDER_FAULT_FLIP_NORMALS},
};

/* Parses a whole argument as a number; -1 when it is not one. */
static int parse_double(const char *s, double *out)
{
    char *end;
    errno = 0;
    *out = strtod(s, &end);
    return (end == s || *end || errno) ? -1 : 0;
}

static void warn(void *user, const char *message)
{
    fprintf(stderr, "w3dc render: %s: warning: %s\n", (const char *)user, message);
}

/* Wall-clock (CLOCK_MONOTONIC) or CPU time of every thread of the process,
 * llvmpipe's included (CLOCK_PROCESS_CPUTIME_ID), in ms. */
static double clock_ms(clockid_t clock)
{
    struct timespec ts;
    clock_gettime(clock, &ts);
    return ts.tv_sec * 1e3 + ts.tv_nsec / 1e6;
}

static double now_ms(void)
{
    return clock_ms(CLOCK_MONOTONIC);
}

static int by_value(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* Renders `repeat` times into *png (the last render), timing each. */
static int render_timed(struct w3dc_render_context *ctx, const struct w3dc_render_scene *scene,
                        const struct w3dc_render_params *params, int repeat, double load_ms,
                        uint8_t **png, size_t *size, struct w3dc_render_error *err)
{
    double times[1000], cpu[1000];
    for (int i = 0; i < repeat; i++) {
        double t0 = now_ms(), c0 = clock_ms(CLOCK_PROCESS_CPUTIME_ID);
        free(*png);
        *png = NULL;
        if (w3dc_render_poster(ctx, scene, params, png, size, err) != 0)
            return -1;
        times[i] = now_ms() - t0;
        cpu[i] = clock_ms(CLOCK_PROCESS_CPUTIME_ID) - c0;
    }
    if (repeat > 1) {
        double first = times[0];
        /* The first render compiles llvmpipe's shaders: left out of the
         * medians. */
        qsort(times + 1, (size_t)repeat - 1, sizeof times[0], by_value);
        qsort(cpu + 1, (size_t)repeat - 1, sizeof cpu[0], by_value);
        fprintf(stderr,
                "render %ux%u: load + context %.1f ms, first %.1f ms, then median %.1f ms"
                " (cpu %.1f ms), min %.1f ms (%d runs)\n",
                (unsigned)params->width, (unsigned)params->height, load_ms, first,
                times[1 + (repeat - 1) / 2], cpu[1 + (repeat - 1) / 2], times[1], repeat);
    }
    return 0;
}

static int compare(int argc, char **argv)
{
    const char *paths[2] = {NULL, NULL}, *diff_path = NULL;
    double tolerance = 24, max_over = 0.002;
    unsigned char *a = NULL, *b = NULL;
    uint8_t *diff_png = NULL;
    size_t a_size, b_size, diff_size;
    struct w3dc_render_diff diff;
    struct w3dc_render_error err;
    int npaths = 0, rc = 1;
    double fraction;
    for (int i = 2; i < argc; i++) {
        const char *opt = argv[i], *val = i + 1 < argc ? argv[i + 1] : NULL;
        double d;
        if (strcmp(opt, "--diff") == 0 && val) {
            diff_path = val;
            i++;
        } else if (strcmp(opt, "--tolerance") == 0 && val && parse_double(val, &d) == 0 &&
                   d >= 0 && d <= 255) {
            tolerance = d;
            i++;
        } else if (strcmp(opt, "--max-over") == 0 && val && parse_double(val, &d) == 0 &&
                   d >= 0 && d <= 1) {
            max_over = d;
            i++;
        } else if (opt[0] != '-' && npaths < 2) {
            paths[npaths++] = opt;
        } else {
            fprintf(stderr, "w3dc render --compare: bad argument '%s'\n", opt);
            return 2;
        }
    }
    if (npaths != 2) {
        usage(stderr);
        return 2;
    }
    if (w3dc_cli_read_file(paths[0], &a, &a_size) != 0 ||
        w3dc_cli_read_file(paths[1], &b, &b_size) != 0)
        goto done;
    if (w3dc_render_compare_png(a, a_size, b, b_size, (unsigned)tolerance, &diff,
                                diff_path ? &diff_png : NULL, &diff_size, &err) != 0) {
        fprintf(stderr, "w3dc render --compare: %s\n", err.message);
        goto done;
    }
    fraction = (double)diff.pixels_over / ((double)diff.width * diff.height);
    printf("%ux%u: %llu pixels over %u (%.4f%%), max delta %u, mean delta %.3f\n",
           (unsigned)diff.width, (unsigned)diff.height, (unsigned long long)diff.pixels_over,
           (unsigned)tolerance, 100 * fraction, (unsigned)diff.max_delta, diff.mean_delta);
    if (diff_path && w3dc_cli_write_file(diff_path, diff_png, diff_size) != 0)
        goto done;
    rc = fraction > max_over;
done:
    free(a);
    free(b);
    free(diff_png);
    return rc;
}

int w3dc_cmd_render(int argc, char **argv)
{
    struct w3dc_render_params params = W3DC_RENDER_PARAMS_DEFAULT;
    struct w3dc_render_load_options options = {warn, NULL, NULL, 0, NULL, NULL};
    const char *input = NULL, *output = NULL;
    struct w3dc_render_scene *scene = NULL;
    struct w3dc_render_context *ctx = NULL;
    struct w3dc_render_error err;
    uint8_t *png = NULL;
    size_t size = 0;
    int rc = 1, repeat = 1;
    double t0;
    if (argc >= 2 && w3dc_cli_is_help(argv[1])) {
        usage(stdout);
        return 0;
    }
    if (argc >= 2 && strcmp(argv[1], "--compare") == 0)
        return compare(argc, argv);
    for (int i = 1; i < argc; i++) {
        const char *opt = argv[i], *val = i + 1 < argc ? argv[i + 1] : NULL;
        double d;
        unsigned w, h;
        char tail;
        if ((strcmp(opt, "-o") == 0 || strcmp(opt, "--output") == 0) && val) {
            output = val;
        } else if (strcmp(opt, "--size") == 0 && val &&
                   sscanf(val, "%ux%u%c", &w, &h, &tail) == 2) {
            params.width = w;
            params.height = h;
        } else if (strcmp(opt, "--time") == 0 && val && parse_double(val, &d) == 0) {
            params.time = d;
        } else if (strcmp(opt, "--yaw") == 0 && val && parse_double(val, &d) == 0) {
            params.yaw = (float)d;
        } else if (strcmp(opt, "--pitch") == 0 && val && parse_double(val, &d) == 0) {
            params.pitch = (float)d;
        } else if (strcmp(opt, "--fault") == 0 && val) {
            size_t k = 0;
            while (k < sizeof faults / sizeof faults[0] && strcmp(val, faults[k].name) != 0)
                k++;
            if (k == sizeof faults / sizeof faults[0]) {
                fprintf(stderr, "w3dc render: unknown fault '%s'\n", val);
                return 2;
            }
            params.faults |= faults[k].bit;
        } else if (strcmp(opt, "--repeat") == 0 && val && parse_double(val, &d) == 0 && d >= 1 &&
                   d <= 1000 && d == (int)d) {
            repeat = (int)d;
        } else if (opt[0] != '-' && !input) {
            input = opt;
            continue;
        } else {
            fprintf(stderr, "w3dc render: bad or incomplete option '%s'\n", opt);
            usage(stderr);
            return 2;
        }
        i++;  /* every option takes a value */
    }
    if (!input || !output) {
        usage(stderr);
        return 2;
    }
    options.warn_user = (void *)input;
    t0 = now_ms();
    if (w3dc_render_scene_load_file(input, &options, &scene, &err) != 0 ||
        w3dc_render_context_create(&ctx, &err) != 0 ||
        render_timed(ctx, scene, &params, repeat, now_ms() - t0, &png, &size, &err) != 0) {
        fprintf(stderr, "w3dc render: %s: %s\n", input, err.message);
        rc = err.result == W3DC_RENDER_BAD_SIZE || err.result == W3DC_RENDER_BAD_PARAMS ? 2 : 1;
        goto done;
    }
    if (w3dc_cli_write_file(output, png, size) == 0)
        rc = 0;
done:
    free(png);
    w3dc_render_context_destroy(ctx);
    w3dc_render_scene_free(scene);
    return rc;
}
