// btf_factor.frag forming two sets at once (RoadPass::draw_factors pairs two factored sets of the
// same directions and group count): the second's basis and sky table at units 28 and 29.
#define ROADLUX_FACTOR_PAIR 1
