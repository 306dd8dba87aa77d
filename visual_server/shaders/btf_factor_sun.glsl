// surface_btf.vert for the sun's factors (btf_factor.frag without btf_factor_lamp.glsl): the
// dry set's sun weights, which the factored road's own draw does not form.
#define ROADLUX_FACTOR_SUN 1
