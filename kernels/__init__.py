"""NVIDIA Warp kernels of warptex: rasterization, shading, perturbation, warping, UV scatter-add.

Pure functions of their arrays, no policy; installed as `warptex.kernels`.
Every module disables Warp's backward code generation: nothing here is ever differentiated.
"""
