/* Unit tests of the anm module: X(name) for each TEST(name). */
