/* Unit tests of the site's dispatch: X(name) for each TEST(name). */
X(site_routes_answer_through_one_dispatch)
X(site_every_error_is_json_with_its_status)
X(site_cors_on_every_route_family)
X(site_live_publishing_is_an_ordinary_route)
X(site_live_without_its_redis_says_so)
