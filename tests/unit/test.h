/* The unit-test registry's assertion macros.
 *
 * A test is `TEST(name) { ... }` in any tests/unit/test_*.c file and a line
 * `X(name)` in that module's list file (tests/unit/list-<module>.h), which
 * tests/unit/test-list.h includes.  A failed assertion prints both values
 * and ends the test; the runner goes on with the next one. */
#ifndef W3DC_TEST_H
#define W3DC_TEST_H

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#define TEST(name) void test_##name(void)

/* Set by a failed assertion; read by the runner. */
extern int test__failed;
void test__fail(const char *file, int line, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
/* Directory of ../shared (or NULL when absent); tests that need it call
 * TEST_NEED_SHARED() first and are counted as skipped without it. */
const char *test_shared_dir(void);
void test__skip(const char *why);
extern int test__skipped;
/* Path under ../shared, in a static buffer that the next call overwrites. */
const char *test_shared_path(const char *relative);

#define TEST_NEED_SHARED()                                                   \
    do {                                                                     \
        if (!test_shared_dir()) {                                            \
            test__skip("../shared is absent (set W3DC_SHARED to its path)"); \
            return;                                                          \
        }                                                                    \
    } while (0)

#define ASSERT(cond)                                                \
    do {                                                            \
        if (!(cond)) {                                              \
            test__fail(__FILE__, __LINE__, "assertion %s", #cond);  \
            return;                                                 \
        }                                                           \
    } while (0)

#define ASSERT_EQ_INT(a, b)                                                  \
    do {                                                                     \
        long long test__a = (long long)(a), test__b = (long long)(b);        \
        if (test__a != test__b) {                                            \
            test__fail(__FILE__, __LINE__, "%s == %s: %lld != %lld", #a, #b, \
                       test__a, test__b);                                    \
            return;                                                          \
        }                                                                    \
    } while (0)

#define ASSERT_EQ_STR(a, b)                                                  \
    do {                                                                     \
        const char *test__a = (a), *test__b = (b);                           \
        if (!test__a || !test__b || strcmp(test__a, test__b) != 0) {         \
            test__fail(__FILE__, __LINE__, "%s == %s: \"%s\" != \"%s\"", #a, \
                       #b, test__a ? test__a : "(null)",                     \
                       test__b ? test__b : "(null)");                        \
            return;                                                          \
        }                                                                    \
    } while (0)

#define ASSERT_NEAR(a, b, tol)                                                \
    do {                                                                      \
        double test__a = (double)(a), test__b = (double)(b);                  \
        if (!(fabs(test__a - test__b) <= (tol))) {                            \
            test__fail(__FILE__, __LINE__, "%s ~= %s: %.9g != %.9g (tol %g)", \
                       #a, #b, test__a, test__b, (double)(tol));              \
            return;                                                           \
        }                                                                     \
    } while (0)

#define ASSERT_MEM_EQ(a, b, n)                                                \
    do {                                                                      \
        const unsigned char *test__a = (const void *)(a);                     \
        const unsigned char *test__b = (const void *)(b);                     \
        size_t test__n = (n), test__i = 0;                                    \
        while (test__i < test__n && test__a[test__i] == test__b[test__i])     \
            test__i++;                                                        \
        if (test__i < test__n) {                                              \
            test__fail(__FILE__, __LINE__,                                    \
                       "%s == %s: byte %zu differs: 0x%02x != 0x%02x", #a,    \
                       #b, test__i, test__a[test__i], test__b[test__i]);      \
            return;                                                           \
        }                                                                     \
    } while (0)

#endif
