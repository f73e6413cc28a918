"""Registers the samplers of fgs_samplers."""

from fgs_core.hookspecs import hookimpl
from fgs_samplers.config import CemSamplerConfig, FreeSpaceSamplerConfig, GridSamplerConfig, SobolSamplerConfig, UniformSamplerConfig


@hookimpl
def fgs_register_components(registry):
    registry.add("sampler", "uniform", UniformSamplerConfig)
    registry.add("sampler", "sobol", SobolSamplerConfig)
    registry.add("sampler", "grid", GridSamplerConfig)
    registry.add("sampler", "cem", CemSamplerConfig)
    registry.add("sampler", "free_space", FreeSpaceSamplerConfig)
