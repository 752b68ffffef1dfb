#include "granular_isph/errors.hpp"

#include <string>

namespace granular_isph {
namespace {
std::string last_input_error;

PetscErrorCode inputAwareHandler(MPI_Comm comm, int line, const char *fun, const char *file, PetscErrorCode n,
                                 PetscErrorType p, const char *mess, void *ctx) {
  if (n == PETSC_ERR_USER_INPUT || n == PETSC_ERR_NOT_CONVERGED || n == kSolveFailed) {
    if (p == PETSC_ERROR_INITIAL && mess) last_input_error = mess;
    return n;
  }
  return PetscTraceBackErrorHandler(comm, line, fun, file, n, p, mess, ctx);
}
} // namespace

PetscErrorCode installErrorHandler() {
  PetscFunctionBeginUser;
  PetscCall(PetscPushErrorHandler(inputAwareHandler, nullptr));
  PetscFunctionReturn(0);
}

const char *lastInputErrorMessage() {
  return last_input_error.c_str();
}

} // namespace granular_isph
