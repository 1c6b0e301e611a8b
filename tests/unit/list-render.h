/* Unit tests of the render module: X(name) for each TEST(name). */
