/* Unit tests of the anm and xform modules: X(name) for each TEST(name). */
X(xform_mul_is_column_major)
X(xform_axis_angle_rodrigues)
X(xform_zero_axis_is_identity)
X(xform_quat_matches_axis_angle)
X(xform_local_matrix_order)
X(xform_scale_orientation)
X(xform_compose_matches_local)
X(xform_invert_affine)
