// btf_factor.frag for a lamp's Gamma (without this file: the sun's and the sky's).
#define ROADLUX_FACTOR_LAMP 1
