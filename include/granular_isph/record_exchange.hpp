#pragma once
// All-to-all exchange of fixed-size records (one particle each), used by migration and by the halo
// build. Parallel machinery only.
#include <petscsys.h>

#include <vector>

namespace granular_isph {

// send_buffer holds send_counts[r] records for rank 0, then rank 1, ...; on return recv_buffer holds
// the records received, grouped by source rank in rank order, and recv_counts their numbers.
PetscErrorCode exchangeRecords(MPI_Comm comm, std::size_t record_bytes, const std::vector<int> &send_counts,
                               const std::vector<char> &send_buffer, std::vector<int> *recv_counts,
                               std::vector<char> *recv_buffer);

} // namespace granular_isph
