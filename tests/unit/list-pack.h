/* Unit tests of the pack module: X(name) for each TEST(name). */
X(pack_skin_rigid_merge_and_weights)
X(pack_node_animation_becomes_bones)
X(pack_node_animation_over_the_bone_limit)
X(pack_six_weights_keep_four_largest)
X(pack_texture_windows_path_converted)
X(pack_texture_missing_is_an_error)
