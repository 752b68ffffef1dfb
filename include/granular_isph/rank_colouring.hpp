#pragma once
// Colours of the ranks such that two ranks whose rows are coupled never share one: the order in which a
// sweep across ranks (block_ssor_cg.cpp) visits their interface rows. Parallel machinery only.

#include <mpi.h>

#include <vector>

namespace granular_isph {

struct RankColours {
  int mine = 0;             // this rank's colour
  int count = 1;            // colours in all
  std::vector<int> of_rank; // every rank's colour (empty on one rank)
};

// Greedy colouring in rank order: rank r takes the smallest colour none of its lower-numbered neighbours
// has. neighbours[r] lists the ranks coupled to r (either direction is enough: the graph is made
// symmetric). Deterministic, so every rank computes the same colours.
std::vector<int> greedyRankColours(const std::vector<std::vector<int>> &neighbours);

// The colours from each rank's own list of coupled ranks (one allgather of the lists).
RankColours colourRanks(MPI_Comm comm, const std::vector<int> &my_neighbours);

} // namespace granular_isph
