"""The mathematics of slosh-planner: slosh models, shapers, splines, the NLP, verification.

Importing it changes nothing in the process's environment; the entry points choose the BLAS
threads (api.__main__.single_threaded_blas).
"""
