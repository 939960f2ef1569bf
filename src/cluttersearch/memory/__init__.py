"""Volumetric memory (paper section 4.3): negative memory, positive memory, decay."""

from .volumetric import MemoryConfig, VolumetricMemory

__all__ = ["MemoryConfig", "VolumetricMemory"]
