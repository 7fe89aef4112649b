"""Pure numerics of spinweb: SI floats and arrays, numba kernels.

This package imports no web, schema or job code (checked by import-linter).
"""
