"""The mathematics of slosh-planner: slosh models, shapers, splines, the NLP, verification.

The NLP's sparse linear algebra (MUMPS) is small and fast single-threaded; threaded BLAS on a
2-core machine only spins (measured: ~10x the system time, no wall-time gain), so one thread is
the default unless the caller chose otherwise before numpy was first imported.
"""

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
    os.environ.setdefault(_var, "1")
