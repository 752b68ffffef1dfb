#pragma once
// Thin RAII layer over parallel HDF5: a file opened collectively on a communicator, datasets of
// N x ncomp values written collectively with hyperslabs (each rank its contiguous block of rows), and
// the attributes the output contract needs. Parallel machinery only.
#include <hdf5.h>
#include <petscsys.h>

#include <cstdint>
#include <string>
#include <vector>

namespace granular_isph {

class H5File {
public:
  H5File() = default;
  H5File(const H5File &) = delete;
  H5File &operator=(const H5File &) = delete;
  ~H5File() { close(); }

  // Collective create (truncating) or read-only open on comm.
  PetscErrorCode create(MPI_Comm comm, const std::string &path);
  PetscErrorCode openRead(MPI_Comm comm, const std::string &path);
  // Serial create or open on one rank only (small index files).
  PetscErrorCode createSerial(const std::string &path);
  void close();
  hid_t id() const { return file_; }
  MPI_Comm comm() const { return comm_; }

private:
  hid_t file_ = -1;
  MPI_Comm comm_ = MPI_COMM_SELF;
};

// Rows [offset, offset + nlocal) of a global [total x ncomp] dataset (ncomp == 1: a 1-D dataset).
PetscErrorCode writeRows(const H5File &file, hid_t location, const std::string &name, hid_t type,
                         const void *data, std::int64_t nlocal, int ncomp, std::int64_t offset,
                         std::int64_t total);
PetscErrorCode readRows(const H5File &file, hid_t location, const std::string &name, hid_t type, void *data,
                        std::int64_t nlocal, int ncomp, std::int64_t offset);
// Shape of a dataset (rows, columns; columns = 1 for 1-D); false when the dataset does not exist.
bool datasetShape(hid_t location, const std::string &name, std::int64_t *rows, int *cols);

PetscErrorCode writeAttribute(hid_t object, const std::string &name, const std::string &value);
PetscErrorCode writeAttribute(hid_t object, const std::string &name, double value);
PetscErrorCode writeAttribute(hid_t object, const std::string &name, std::int64_t value);
PetscErrorCode readAttribute(hid_t object, const std::string &name, double *value);
PetscErrorCode readAttribute(hid_t object, const std::string &name, std::int64_t *value);
PetscErrorCode readAttribute(hid_t object, const std::string &name, std::string *value);

// This rank's block of `total` rows split evenly over the ranks of comm.
void evenBlock(MPI_Comm comm, std::int64_t total, std::int64_t *offset, std::int64_t *count);
// The first global row of this rank's `nlocal` rows and the global total.
PetscErrorCode globalOffset(MPI_Comm comm, std::int64_t nlocal, std::int64_t *offset, std::int64_t *total);

} // namespace granular_isph
