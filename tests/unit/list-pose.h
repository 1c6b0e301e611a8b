/* Unit tests of the pose module: X(name) for each TEST(name). */
