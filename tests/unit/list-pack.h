/* Unit tests of the pack module: X(name) for each TEST(name). */
