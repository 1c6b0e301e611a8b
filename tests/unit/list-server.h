/* Unit tests of the server module: X(name) for each TEST(name). */
