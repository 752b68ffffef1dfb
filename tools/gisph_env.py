"""The environment the tools and tests run MPI jobs in: that of tools/mpi_env.sh (Open MPI as root,
one OpenMP thread per rank), read by sourcing the script, so the two cannot drift apart."""
import os
import subprocess

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def mpi_env():
    out = subprocess.run(["bash", "-c", f"source '{ROOT}/tools/mpi_env.sh' && env -0"], check=True,
                         capture_output=True).stdout
    env = dict(os.environ)
    for item in out.split(b"\0"):
        if b"=" in item:
            key, value = item.split(b"=", 1)
            env[key.decode()] = value.decode()
    return env
