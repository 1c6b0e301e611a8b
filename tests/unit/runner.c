/* The unit-test runner: `unit-tests` runs every test, `unit-tests NAME...`
 * runs the named ones, `unit-tests --list` prints the names.  Each test runs
 * in this process, one after the other; the last line is the summary
 * "N passed, N failed, N skipped" that tests/run.sh adds up. */
#include <stdarg.h>
#include <stdlib.h>
#include <sys/stat.h>

#include "test.h"

#define X(name) TEST(name);
#include "test-list.h"
#undef X

struct test_entry {
    const char *name;
    void (*run)(void);
};

static const struct test_entry tests[] = {
#define X(name) {#name, test_##name},
#include "test-list.h"
#undef X
    {NULL, NULL},
};

int test__failed;
int test__skipped;

void test__fail(const char *file, int line, const char *fmt, ...)
{
    va_list ap;
    fprintf(stdout, "    %s:%d: ", file, line);
    va_start(ap, fmt);
    vfprintf(stdout, fmt, ap);
    va_end(ap);
    fputc('\n', stdout);
    test__failed = 1;
}

void test__skip(const char *why)
{
    printf("    skipped: %s\n", why);
    test__skipped = 1;
}

const char *test_shared_dir(void)
{
    static int looked;
    static const char *dir;
    struct stat st;
    if (!looked) {
        const char *env = getenv("W3DC_SHARED");
        const char *candidate = env && *env ? env : "../shared";
        looked = 1;
        if (stat(candidate, &st) == 0 && S_ISDIR(st.st_mode))
            dir = candidate;
    }
    return dir;
}

const char *test_shared_path(const char *relative)
{
    static char path[4096];
    snprintf(path, sizeof path, "%s/%s", test_shared_dir(), relative);
    return path;
}

static int run_one(const struct test_entry *t)
{
    test__failed = 0;
    test__skipped = 0;
    t->run();
    printf("%s %s\n", test__failed ? "FAIL" : test__skipped ? "skip" : "ok  ",
           t->name);
    fflush(stdout);
    return test__failed ? 1 : test__skipped ? 2 : 0;
}

int main(int argc, char **argv)
{
    int counts[3] = {0, 0, 0}; /* passed, failed, skipped */
    if (argc == 2 && strcmp(argv[1], "--list") == 0) {
        for (const struct test_entry *t = tests; t->name; t++)
            puts(t->name);
        return 0;
    }
    if (argc == 1) {
        for (const struct test_entry *t = tests; t->name; t++)
            counts[run_one(t)]++;
    } else {
        for (int i = 1; i < argc; i++) {
            const struct test_entry *t = tests;
            while (t->name && strcmp(t->name, argv[i]) != 0)
                t++;
            if (!t->name) {
                printf("FAIL %s: no such test (unit-tests --list)\n", argv[i]);
                counts[1]++;
                continue;
            }
            counts[run_one(t)]++;
        }
    }
    printf("unit: %d passed, %d failed, %d skipped\n", counts[0], counts[1],
           counts[2]);
    return counts[1] ? 1 : 0;
}
