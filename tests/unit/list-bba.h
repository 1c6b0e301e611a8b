/* Unit tests of the bba module: X(name) for each TEST(name). */
