# Sourced by the run and test scripts: Open MPI as root (CI runs as root), one OpenMP thread per rank
# (Debian's hypre is built with OpenMP; see docs/performance.md).
export OMPI_ALLOW_RUN_AS_ROOT=1
export OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
export OMP_NUM_THREADS=1
# Shared-memory transport only on one machine; silences the warning about missing network devices.
export OMPI_MCA_btl=self,vader
export OMPI_MCA_rmaps_base_oversubscribe=1
