// surface_btf.vert for BTF_FACTORED's outline band: vertices pulled from the road's buffer.
#define ROADLUX_FACTOR_OUTLINE 1
