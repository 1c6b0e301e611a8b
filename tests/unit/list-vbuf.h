/* Unit tests of the vbuf module: X(name) for each TEST(name). */
