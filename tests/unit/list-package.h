/* Unit tests of the package module: X(name) for each TEST(name). */
