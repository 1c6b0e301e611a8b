/* Unit tests of the render module: X(name) for each TEST(name). */
X(render_strerror_covers_every_result)
X(render_scene_loads_from_memory)
X(render_draws_materials_and_texture)
X(render_corrupt_texture_is_a_warning)
X(render_load_errors_name_the_file)
X(render_params_are_checked)
X(render_threads_share_a_scene)
X(render_compare_png)
