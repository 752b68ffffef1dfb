#include "granular_isph/hdf5_io.hpp"

#include <cstring>

namespace granular_isph {

PetscErrorCode H5File::create(MPI_Comm comm, const std::string &path) {
  PetscFunctionBeginUser;
  close();
  comm_ = comm;
  hid_t fapl = H5Pcreate(H5P_FILE_ACCESS);
  H5Pset_fapl_mpio(fapl, comm, MPI_INFO_NULL);
  file_ = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl);
  H5Pclose(fapl);
  PetscCheck(file_ >= 0, comm, PETSC_ERR_FILE_OPEN, "cannot create HDF5 file %s", path.c_str());
  PetscFunctionReturn(0);
}

PetscErrorCode H5File::openRead(MPI_Comm comm, const std::string &path) {
  PetscFunctionBeginUser;
  close();
  comm_ = comm;
  hid_t fapl = H5Pcreate(H5P_FILE_ACCESS);
  H5Pset_fapl_mpio(fapl, comm, MPI_INFO_NULL);
  H5E_auto2_t func;
  void *data;
  H5Eget_auto2(H5E_DEFAULT, &func, &data);
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  file_ = H5Fopen(path.c_str(), H5F_ACC_RDONLY, fapl);
  H5Eset_auto2(H5E_DEFAULT, func, data);
  H5Pclose(fapl);
  PetscCheck(file_ >= 0, PETSC_COMM_SELF, PETSC_ERR_USER_INPUT, "%s: not a readable HDF5 file", path.c_str());
  PetscFunctionReturn(0);
}

PetscErrorCode H5File::createSerial(const std::string &path) {
  PetscFunctionBeginUser;
  close();
  comm_ = MPI_COMM_SELF;
  file_ = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  PetscCheck(file_ >= 0, PETSC_COMM_SELF, PETSC_ERR_FILE_OPEN, "cannot create HDF5 file %s", path.c_str());
  PetscFunctionReturn(0);
}

void H5File::close() {
  if (file_ >= 0) H5Fclose(file_);
  file_ = -1;
}

namespace {
hid_t collectiveTransfer(const H5File &file) {
  hid_t dxpl = H5Pcreate(H5P_DATASET_XFER);
  if (file.comm() != MPI_COMM_SELF) H5Pset_dxpl_mpio(dxpl, H5FD_MPIO_COLLECTIVE);
  return dxpl;
}

// File and memory spaces selecting rows [offset, offset + nlocal).
void selectRows(hid_t filespace, std::int64_t nlocal, int ncomp, std::int64_t offset, hid_t *memspace) {
  const hsize_t start[2] = {static_cast<hsize_t>(offset), 0};
  const hsize_t count[2] = {static_cast<hsize_t>(nlocal), static_cast<hsize_t>(ncomp)};
  const int rank = ncomp == 1 ? 1 : 2;
  *memspace = H5Screate_simple(rank, count, nullptr);
  if (nlocal == 0) {
    H5Sselect_none(filespace);
    H5Sselect_none(*memspace);
  } else {
    H5Sselect_hyperslab(filespace, H5S_SELECT_SET, start, nullptr, count, nullptr);
  }
}
} // namespace

PetscErrorCode writeRows(const H5File &file, hid_t location, const std::string &name, hid_t type,
                         const void *data, std::int64_t nlocal, int ncomp, std::int64_t offset,
                         std::int64_t total) {
  PetscFunctionBeginUser;
  const hsize_t dims[2] = {static_cast<hsize_t>(total), static_cast<hsize_t>(ncomp)};
  hid_t filespace = H5Screate_simple(ncomp == 1 ? 1 : 2, dims, nullptr);
  hid_t dset = H5Dcreate2(location, name.c_str(), type, filespace, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  PetscCheck(dset >= 0, PETSC_COMM_SELF, PETSC_ERR_FILE_WRITE, "cannot create dataset %s", name.c_str());
  hid_t memspace;
  selectRows(filespace, nlocal, ncomp, offset, &memspace);
  hid_t dxpl = collectiveTransfer(file);
  const herr_t status = H5Dwrite(dset, type, memspace, filespace, dxpl, data);
  H5Pclose(dxpl);
  H5Sclose(memspace);
  H5Sclose(filespace);
  H5Dclose(dset);
  PetscCheck(status >= 0, PETSC_COMM_SELF, PETSC_ERR_FILE_WRITE, "cannot write dataset %s", name.c_str());
  PetscFunctionReturn(0);
}

PetscErrorCode readRows(const H5File &file, hid_t location, const std::string &name, hid_t type, void *data,
                        std::int64_t nlocal, int ncomp, std::int64_t offset) {
  PetscFunctionBeginUser;
  hid_t dset = H5Dopen2(location, name.c_str(), H5P_DEFAULT);
  PetscCheck(dset >= 0, PETSC_COMM_SELF, PETSC_ERR_FILE_READ, "missing dataset %s", name.c_str());
  hid_t filespace = H5Dget_space(dset);
  hid_t memspace;
  selectRows(filespace, nlocal, ncomp, offset, &memspace);
  hid_t dxpl = collectiveTransfer(file);
  const herr_t status = H5Dread(dset, type, memspace, filespace, dxpl, data);
  H5Pclose(dxpl);
  H5Sclose(memspace);
  H5Sclose(filespace);
  H5Dclose(dset);
  PetscCheck(status >= 0, PETSC_COMM_SELF, PETSC_ERR_FILE_READ, "cannot read dataset %s", name.c_str());
  PetscFunctionReturn(0);
}

bool datasetShape(hid_t location, const std::string &name, std::int64_t *rows, int *cols) {
  if (H5Lexists(location, name.c_str(), H5P_DEFAULT) <= 0) return false;
  hid_t dset = H5Dopen2(location, name.c_str(), H5P_DEFAULT);
  if (dset < 0) return false;
  hid_t space = H5Dget_space(dset);
  hsize_t dims[2] = {0, 1};
  const int rank = H5Sget_simple_extent_ndims(space);
  H5Sget_simple_extent_dims(space, dims, nullptr);
  H5Sclose(space);
  H5Dclose(dset);
  *rows = static_cast<std::int64_t>(dims[0]);
  *cols = rank == 2 ? static_cast<int>(dims[1]) : 1;
  return rank == 1 || rank == 2;
}

namespace {
PetscErrorCode writeScalarAttribute(hid_t object, const std::string &name, hid_t type, const void *value) {
  PetscFunctionBeginUser;
  if (H5Aexists(object, name.c_str()) > 0) H5Adelete(object, name.c_str());
  hid_t space = H5Screate(H5S_SCALAR);
  hid_t attr = H5Acreate2(object, name.c_str(), type, space, H5P_DEFAULT, H5P_DEFAULT);
  const herr_t status = H5Awrite(attr, type, value);
  H5Aclose(attr);
  H5Sclose(space);
  PetscCheck(status >= 0, PETSC_COMM_SELF, PETSC_ERR_FILE_WRITE, "cannot write attribute %s", name.c_str());
  PetscFunctionReturn(0);
}

PetscErrorCode readScalarAttribute(hid_t object, const std::string &name, hid_t type, void *value) {
  PetscFunctionBeginUser;
  PetscCheck(H5Aexists(object, name.c_str()) > 0, PETSC_COMM_SELF, PETSC_ERR_FILE_READ,
             "missing attribute %s", name.c_str());
  hid_t attr = H5Aopen(object, name.c_str(), H5P_DEFAULT);
  const herr_t status = H5Aread(attr, type, value);
  H5Aclose(attr);
  PetscCheck(status >= 0, PETSC_COMM_SELF, PETSC_ERR_FILE_READ, "cannot read attribute %s", name.c_str());
  PetscFunctionReturn(0);
}
} // namespace

PetscErrorCode writeAttribute(hid_t object, const std::string &name, const std::string &value) {
  PetscFunctionBeginUser;
  hid_t type = H5Tcopy(H5T_C_S1);
  H5Tset_size(type, value.size() + 1);
  H5Tset_strpad(type, H5T_STR_NULLTERM);
  PetscCall(writeScalarAttribute(object, name, type, value.c_str()));
  H5Tclose(type);
  PetscFunctionReturn(0);
}

PetscErrorCode writeAttribute(hid_t object, const std::string &name, double value) {
  return writeScalarAttribute(object, name, H5T_NATIVE_DOUBLE, &value);
}

PetscErrorCode writeAttribute(hid_t object, const std::string &name, std::int64_t value) {
  return writeScalarAttribute(object, name, H5T_NATIVE_INT64, &value);
}

PetscErrorCode readAttribute(hid_t object, const std::string &name, double *value) {
  return readScalarAttribute(object, name, H5T_NATIVE_DOUBLE, value);
}

PetscErrorCode readAttribute(hid_t object, const std::string &name, std::int64_t *value) {
  return readScalarAttribute(object, name, H5T_NATIVE_INT64, value);
}

PetscErrorCode readAttribute(hid_t object, const std::string &name, std::string *value) {
  PetscFunctionBeginUser;
  PetscCheck(H5Aexists(object, name.c_str()) > 0, PETSC_COMM_SELF, PETSC_ERR_FILE_READ,
             "missing attribute %s", name.c_str());
  hid_t attr = H5Aopen(object, name.c_str(), H5P_DEFAULT);
  hid_t type = H5Aget_type(attr);
  const std::size_t size = H5Tget_size(type);
  std::vector<char> buf(size + 1, '\0');
  hid_t memtype = H5Tcopy(H5T_C_S1);
  H5Tset_size(memtype, size);
  const herr_t status = H5Aread(attr, memtype, buf.data());
  H5Tclose(memtype);
  H5Tclose(type);
  H5Aclose(attr);
  PetscCheck(status >= 0, PETSC_COMM_SELF, PETSC_ERR_FILE_READ, "cannot read attribute %s", name.c_str());
  *value = buf.data();
  PetscFunctionReturn(0);
}

void evenBlock(MPI_Comm comm, std::int64_t total, std::int64_t *offset, std::int64_t *count) {
  int rank, size;
  MPI_Comm_rank(comm, &rank);
  MPI_Comm_size(comm, &size);
  const std::int64_t begin = total * rank / size, end = total * (rank + 1) / size;
  *offset = begin;
  *count = end - begin;
}

PetscErrorCode globalOffset(MPI_Comm comm, std::int64_t nlocal, std::int64_t *offset, std::int64_t *total) {
  PetscFunctionBeginUser;
  int rank;
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  *offset = 0;
  PetscCallMPI(MPI_Exscan(&nlocal, offset, 1, MPI_INT64_T, MPI_SUM, comm));
  if (rank == 0) *offset = 0;
  PetscCallMPI(MPI_Allreduce(&nlocal, total, 1, MPI_INT64_T, MPI_SUM, comm));
  PetscFunctionReturn(0);
}

} // namespace granular_isph
