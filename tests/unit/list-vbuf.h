/* Unit tests of the vbuf module: X(name) for each TEST(name). */
X(vbuf_mesh_round_trip)
X(vbuf_mesh_positions_only)
X(vbuf_mesh_refuses_bad_input)
X(vbuf_mesh_truncation_sweep)
X(vbuf_mesh_damage)
X(vbuf_skeleton_round_trip)
X(vbuf_animation_round_trip)
