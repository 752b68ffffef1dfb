#include "granular_isph/rank_colouring.hpp"

#include <algorithm>
#include <numeric>

namespace granular_isph {

std::vector<int> greedyRankColours(const std::vector<std::vector<int>> &neighbours) {
  const int ranks = static_cast<int>(neighbours.size());
  std::vector<std::vector<int>> graph(ranks);
  for (int r = 0; r < ranks; ++r)
    for (int s : neighbours[r])
      if (s != r && s >= 0 && s < ranks) {
        graph[r].push_back(s);
        graph[s].push_back(r);
      }
  std::vector<int> colour(ranks, 0);
  std::vector<char> taken;
  for (int r = 0; r < ranks; ++r) {
    taken.assign(graph[r].size() + 1, 0);
    for (int s : graph[r])
      if (s < r && colour[s] < static_cast<int>(taken.size())) taken[colour[s]] = 1;
    colour[r] = static_cast<int>(std::find(taken.begin(), taken.end(), 0) - taken.begin());
  }
  return colour;
}

RankColours colourRanks(MPI_Comm comm, const std::vector<int> &my_neighbours) {
  int ranks = 1, rank = 0;
  MPI_Comm_size(comm, &ranks);
  MPI_Comm_rank(comm, &rank);
  RankColours result;
  if (ranks == 1) return result;
  const int mine = static_cast<int>(my_neighbours.size());
  std::vector<int> counts(ranks), offsets(ranks, 0);
  MPI_Allgather(&mine, 1, MPI_INT, counts.data(), 1, MPI_INT, comm);
  std::partial_sum(counts.begin(), counts.end() - 1, offsets.begin() + 1);
  std::vector<int> all(static_cast<std::size_t>(offsets.back() + counts.back()));
  MPI_Allgatherv(my_neighbours.data(), mine, MPI_INT, all.data(), counts.data(), offsets.data(), MPI_INT,
                 comm);
  std::vector<std::vector<int>> neighbours(ranks);
  for (int r = 0; r < ranks; ++r)
    neighbours[r].assign(all.begin() + offsets[r], all.begin() + offsets[r] + counts[r]);
  result.of_rank = greedyRankColours(neighbours);
  result.mine = result.of_rank[rank];
  result.count = 1 + *std::max_element(result.of_rank.begin(), result.of_rank.end());
  return result;
}

} // namespace granular_isph
