#pragma once
// Error discipline. Bad user input is reported as one line naming the option, the value and what is
// allowed (PETSC_ERR_USER_INPUT, no traceback); so is a run that stops because a linear solve failed
// (kSolveFailed) or a scheme went unstable (PETSC_ERR_NOT_CONVERGED), both detected on every rank
// together. Every other error keeps PETSc's traceback.
#include <petscsys.h>

namespace granular_isph {

// A linear solve diverged or returned a non-finite solution. Raised at the end of the solve, with
// every PETSc object consistent, so the time loop can restore the step's start and retry it with a
// smaller dt (-dt_retries); an unstable scheme (PETSC_ERR_NOT_CONVERGED) is not retried.
constexpr PetscErrorCode kSolveFailed = PETSC_ERR_CONV_FAILED;

// Raise a user-input error. Only call it where every rank sees the same input, so all ranks stop together.
#define GISPH_INPUT_CHECK(cond, ...) PetscCheck(cond, PETSC_COMM_SELF, PETSC_ERR_USER_INPUT, __VA_ARGS__)

// Installs the handler that keeps user-input errors quiet (main prints them once).
PetscErrorCode installErrorHandler();

// The message of the last user-input error (empty when there was none).
const char *lastInputErrorMessage();

} // namespace granular_isph
