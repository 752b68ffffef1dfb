// granular_isph: fully implicit incompressible SPH for granular flows.
//
//   mpirun -n 2 granular_isph -options_file input/default.opts [-option value ...]
//   granular_isph -help          lists every option of ours with its default and unit
#include "granular_isph/config.hpp"
#include "granular_isph/errors.hpp"
#include "granular_isph/options_file.hpp"
#include "granular_isph/simulation.hpp"

#include <petscsys.h>

#include <cstdio>
#include <cstring>
#include <string>

using namespace granular_isph;

static const char help[] = "granular_isph: fully implicit ISPH for granular flows (mu(I) rheology).\n"
                           "Usage: mpirun -n 2 granular_isph -options_file case.opts [-option value ...]\n\n";

namespace {
// PETSc would abort with a traceback on an unreadable or malformed -options_file; say it in one line.
std::string badOptionsFile(int argc, char **argv, std::string *case_file) {
  for (int k = 1; k + 1 < argc; ++k)
    if (std::strcmp(argv[k], "-options_file") == 0) {
      *case_file = argv[k + 1];
      const std::string problem = optionsFileProblem(argv[k + 1]);
      if (!problem.empty()) return problem;
    }
  return "";
}

PetscErrorCode runMain(const std::string &case_file) {
  PetscFunctionBeginUser;
  Config config;
  config.case_file = case_file;
  // 1. options: read and validate every setting before anything is written
  PetscCall(configFromOptions(PETSC_COMM_WORLD, &config));
  PetscBool help_requested = PETSC_FALSE;
  PetscCall(PetscOptionsHasName(nullptr, nullptr, "-help", &help_requested));
  Simulation simulation(PETSC_COMM_WORLD, config);
  PetscCall(simulation.setFromOptions()); // with -help: lists the -visc_ and -ppe_ solver options
  if (help_requested) PetscFunctionReturn(0);
  PetscCall(checkUnusedOptions(config, SolverOptions::Deferred));
  // 2. scene, decomposition, initial output
  PetscCall(simulation.setUp());
  // 3. time loop
  PetscCall(simulation.run());
  PetscFunctionReturn(0);
}
} // namespace

int main(int argc, char **argv) {
  std::string case_file;
  const std::string bad_file = badOptionsFile(argc, argv, &case_file);
  if (!bad_file.empty()) {
    std::fprintf(stderr, "granular_isph: error: %s\n", bad_file.c_str());
    return 1;
  }
  PetscErrorCode ierr = PetscInitialize(&argc, &argv, nullptr, help);
  if (ierr) return static_cast<int>(ierr);
  ierr = installErrorHandler();
  if (!ierr) ierr = runMain(case_file);
  if (ierr == PETSC_ERR_USER_INPUT || ierr == PETSC_ERR_NOT_CONVERGED || ierr == kSolveFailed) {
    // all three are detected on every rank together: report once, finalise, exit non-zero
    int rank = 0;
    MPI_Comm_rank(PETSC_COMM_WORLD, &rank);
    if (rank == 0)
      std::fprintf(stderr, "granular_isph: %s: %s\n", ierr == PETSC_ERR_USER_INPUT ? "error" : "stopped",
                   lastInputErrorMessage());
    PetscFinalize();
    return ierr == PETSC_ERR_USER_INPUT ? 1 : 2;
  }
  if (ierr) {
    // Not an input error: PETSc printed the traceback; other ranks may be waiting in a collective.
    MPI_Abort(PETSC_COMM_WORLD, static_cast<int>(ierr));
    return static_cast<int>(ierr);
  }
  ierr = PetscFinalize();
  return static_cast<int>(ierr);
}
