#include "granular_isph/record_exchange.hpp"

#include <cstdint>
#include <numeric>

namespace granular_isph {

PetscErrorCode exchangeRecords(MPI_Comm comm, std::size_t record_bytes, const std::vector<int> &send_counts,
                               const std::vector<char> &send_buffer, std::vector<int> *recv_counts,
                               std::vector<char> *recv_buffer) {
  PetscFunctionBeginUser;
  int size;
  PetscCallMPI(MPI_Comm_size(comm, &size));
  recv_counts->assign(size, 0);
  PetscCallMPI(MPI_Alltoall(send_counts.data(), 1, MPI_INT, recv_counts->data(), 1, MPI_INT, comm));
  std::vector<int> send_displs(size, 0), recv_displs(size, 0);
  for (int r = 1; r < size; ++r) {
    send_displs[r] = send_displs[r - 1] + send_counts[r - 1];
    recv_displs[r] = recv_displs[r - 1] + (*recv_counts)[r - 1];
  }
  const std::size_t received = std::accumulate(recv_counts->begin(), recv_counts->end(), std::size_t{0});
  // counts and displacements are in records, so only the record count must fit an int
  PetscCheck(received < static_cast<std::size_t>(INT32_MAX) &&
                 send_buffer.size() / record_bytes < static_cast<std::size_t>(INT32_MAX),
             comm, PETSC_ERR_SUP, "more than 2^31 particle records in one exchange");
  recv_buffer->resize(received * record_bytes);
  MPI_Datatype record;
  PetscCallMPI(MPI_Type_contiguous(static_cast<int>(record_bytes), MPI_BYTE, &record));
  PetscCallMPI(MPI_Type_commit(&record));
  PetscCallMPI(MPI_Alltoallv(send_buffer.data(), send_counts.data(), send_displs.data(), record,
                             recv_buffer->data(), recv_counts->data(), recv_displs.data(), record, comm));
  PetscCallMPI(MPI_Type_free(&record));
  PetscFunctionReturn(0);
}

} // namespace granular_isph
