"""The test session runs as the service does: one BLAS/OpenMP thread (see
api.__main__.single_threaded_blas), chosen before any test module imports numpy."""

from api.__main__ import single_threaded_blas

single_threaded_blas()
