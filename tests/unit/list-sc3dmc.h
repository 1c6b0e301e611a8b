/* Unit tests of the sc3dmc module: X(name) for each TEST(name). */
