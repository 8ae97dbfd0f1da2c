#include "membrane/planner/partition_planner.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numeric>
#include <optional>
#include <stdexcept>
#include <string>

#include "membrane/planner/nearest_node.hpp"

namespace membrane::planner {
namespace {

using Clock = std::chrono::steady_clock;
using Weight = std::int64_t;

constexpr int kNoPart = -1;
constexpr int kTries = 3;             // coarse depths to grow from (each with both growth rules)
constexpr int kSelectDepthsDown = 3;  // below the shallowest of them, where the best is kept
constexpr int kRefinePasses = 8;
constexpr std::size_t kHillClimbTiles = 512;  // graphs up to this size also get hillClimb()...
constexpr int kHillClimbPasses = 4;           // ...this many passes at most

// One depth's assignment, with each tile's edge weight to its own part (inner) and to others
// (outer) and the list of tiles on a boundary, kept up to date by move().
struct State {
  const TileGraph* graph = nullptr;
  int parts = 0;
  Weight maxWeight = 0;
  std::vector<int> part;
  std::vector<Weight> partWeight;
  std::vector<std::uint32_t> partTiles;
  std::vector<Weight> inner, outer;
  std::vector<char> fixed;
  // Tiles with outer > 0, and possibly some that no longer are (dropped by pruneBoundary()).
  std::vector<std::uint32_t> boundary;
  std::vector<char> listed;
  // Scratch for connections(): weight to each part, and which parts were touched.
  std::vector<Weight> link;
  std::vector<int> touched;
  // Scratch for keepsConnected(): 2 * round marks the neighbourhood, 2 * round + 1 the reached.
  std::vector<std::uint32_t> mark;
  std::uint32_t round = 0;
  std::vector<std::uint32_t> stack;

  State(const TileGraph& g, int k, Weight bound)
      : graph(&g), parts(k), maxWeight(bound), part(g.tileCount(), kNoPart), partWeight(std::size_t(k), 0),
        partTiles(std::size_t(k), 0), inner(g.tileCount(), 0), outer(g.tileCount(), 0), fixed(g.tileCount(), 0),
        listed(g.tileCount(), 0), link(std::size_t(k), 0), mark(g.tileCount(), 0) {}

  std::size_t size() const { return part.size(); }
  Weight weightOf(std::uint32_t v) const { return Weight(graph->weight[v]); }

  // Recomputes weights, degrees and the boundary from `part`.
  void recount() {
    std::fill(partWeight.begin(), partWeight.end(), 0);
    std::fill(partTiles.begin(), partTiles.end(), 0);
    std::fill(listed.begin(), listed.end(), 0);
    boundary.clear();
    for (std::uint32_t v = 0; v < size(); ++v) {
      partWeight[std::size_t(part[v])] += weightOf(v);
      ++partTiles[std::size_t(part[v])];
      Weight in = 0, out = 0;
      for (std::uint32_t e = graph->offsets[v]; e < graph->offsets[v + 1]; ++e)
        (part[graph->neighbours[e]] == part[v] ? in : out) += graph->edgeWeight[e];
      inner[v] = in;
      outer[v] = out;
      list(v);
    }
  }

  void list(std::uint32_t v) {
    if (outer[v] > 0 && !listed[v]) {
      listed[v] = 1;
      boundary.push_back(v);
    }
  }

  void pruneBoundary() {
    std::erase_if(boundary, [&](std::uint32_t v) {
      if (outer[v] > 0) return false;
      listed[v] = 0;
      return true;
    });
  }

  // Fills link[p] for every part p that v touches (its own included) and lists them in touched.
  void connections(std::uint32_t v) {
    for (const int p : touched) link[std::size_t(p)] = 0;
    touched.clear();
    for (std::uint32_t e = graph->offsets[v]; e < graph->offsets[v + 1]; ++e) {
      const int p = part[graph->neighbours[e]];
      if (link[std::size_t(p)] == 0) touched.push_back(p);
      link[std::size_t(p)] += graph->edgeWeight[e];
    }
  }

  void move(std::uint32_t v, int to) {
    const int from = part[v];
    if (from == to) return;
    partWeight[std::size_t(from)] -= weightOf(v);
    partWeight[std::size_t(to)] += weightOf(v);
    --partTiles[std::size_t(from)];
    ++partTiles[std::size_t(to)];
    part[v] = to;
    Weight in = 0, out = 0;
    for (std::uint32_t e = graph->offsets[v]; e < graph->offsets[v + 1]; ++e) {
      const std::uint32_t u = graph->neighbours[e];
      const Weight w = graph->edgeWeight[e];
      if (part[u] == from) {
        inner[u] -= w;
        outer[u] += w;
        list(u);
      } else if (part[u] == to) {
        inner[u] += w;
        outer[u] -= w;
      }
      (part[u] == to ? in : out) += w;
    }
    inner[v] = in;
    outer[v] = out;
    list(v);
  }

  bool movable(std::uint32_t v) const { return outer[v] > 0 && !fixed[v] && partTiles[std::size_t(part[v])] > 1; }

  // Whether v's part stays connected without v, judged within two steps of v: its neighbours
  // in the part must reach each other there. Conservative (a longer way round counts as none),
  // which keeps refinement and balancing from cutting a part in pieces.
  bool keepsConnected(std::uint32_t v) {
    const int p = part[v];
    if (++round >= std::numeric_limits<std::uint32_t>::max() / 2) {
      std::fill(mark.begin(), mark.end(), 0);
      round = 1;
    }
    const std::uint32_t inside = 2 * round, reached = 2 * round + 1;
    std::uint32_t first = 0;
    std::size_t same = 0;
    for (std::uint32_t e = graph->offsets[v]; e < graph->offsets[v + 1]; ++e) {
      const std::uint32_t u = graph->neighbours[e];
      if (part[u] != p) continue;
      if (same++ == 0) first = u;
      mark[u] = inside;
      for (std::uint32_t f = graph->offsets[u]; f < graph->offsets[u + 1]; ++f) {
        const std::uint32_t w = graph->neighbours[f];
        if (w != v && part[w] == p) mark[w] = inside;
      }
    }
    if (same <= 1) return true;
    stack.assign(1, first);
    mark[first] = reached;
    while (!stack.empty()) {
      const std::uint32_t u = stack.back();
      stack.pop_back();
      for (std::uint32_t f = graph->offsets[u]; f < graph->offsets[u + 1]; ++f) {
        const std::uint32_t w = graph->neighbours[f];
        if (mark[w] == inside) {
          mark[w] = reached;
          stack.push_back(w);
        }
      }
    }
    for (std::uint32_t e = graph->offsets[v]; e < graph->offsets[v + 1]; ++e) {
      const std::uint32_t u = graph->neighbours[e];
      if (part[u] == p && mark[u] != reached) return false;
    }
    return true;
  }
};

int heaviestPart(const State& s) {
  return int(std::max_element(s.partWeight.begin(), s.partWeight.end()) - s.partWeight.begin());
}

struct Move {
  bool found = false;
  std::uint32_t tile = 0;
  int to = kNoPart;
  Weight gain = 0;
};

// The boundary move out of part `from` (into `only`, or any neighbouring part for kNoPart) that
// leaves the destination at most `limit`, saving the most cut edges, then feeding the lighter
// part, then the lowest tile.
Move bestMoveOut(State& s, int from, int only, Weight limit) {
  s.pruneBoundary();
  Move best;
  Weight bestDestination = 0;
  for (const std::uint32_t v : s.boundary) {
    if (s.part[v] != from || !s.movable(v)) continue;
    s.connections(v);
    const Weight w = s.weightOf(v);
    for (const int to : s.touched) {
      if (to == from || (only != kNoPart && to != only)) continue;
      const Weight destination = s.partWeight[std::size_t(to)];
      if (destination + w > limit) continue;
      const Weight gain = s.link[std::size_t(to)] - s.inner[v];
      const bool wins = !best.found || gain > best.gain || (gain == best.gain && destination < bestDestination) ||
                        (gain == best.gain && destination == bestDestination && v < best.tile);
      if (wins && s.keepsConnected(v)) {
        best = {true, v, to, gain};
        bestDestination = destination;
      }
    }
  }
  return best;
}

// Parts from `from` to the nearest part (fewest steps between neighbouring parts) with room for
// the graph's largest tile; empty when none can be reached.
std::vector<int> pathToRoom(State& s, int from) {
  s.pruneBoundary();
  const std::size_t k = std::size_t(s.parts);
  std::vector<char> adjacent(k * k, 0);
  for (const std::uint32_t v : s.boundary) {
    if (!s.movable(v)) continue;
    for (std::uint32_t e = s.graph->offsets[v]; e < s.graph->offsets[v + 1]; ++e)
      adjacent[std::size_t(s.part[v]) * k + std::size_t(s.part[s.graph->neighbours[e]])] = 1;
  }
  const Weight maxTile = Weight(*std::max_element(s.graph->weight.begin(), s.graph->weight.end()));
  std::vector<int> previous(k, kNoPart);
  std::vector<int> queue{from};
  previous[std::size_t(from)] = from;
  for (std::size_t head = 0; head < queue.size(); ++head) {
    const int p = queue[head];
    if (p != from && s.partWeight[std::size_t(p)] + maxTile <= s.maxWeight) {
      std::vector<int> path;
      for (int q = p; q != from; q = previous[std::size_t(q)]) path.push_back(q);
      path.push_back(from);
      std::reverse(path.begin(), path.end());
      return path;
    }
    for (std::size_t q = 0; q < k; ++q) {
      if (adjacent[std::size_t(p) * k + q] && previous[q] == kNoPart) {
        previous[q] = p;
        queue.push_back(int(q));
      }
    }
  }
  return {};
}

// Moves boundary tiles out of the heaviest part while it is above the bound: straight into a
// neighbouring part with room when one has it, else along a chain of neighbouring parts to the
// nearest one with room (each passing a tile on, the last step first), else into a neighbour
// it leaves lighter than itself. Each move is the cheapest in cut edges that does it.
void balance(State& s) {
  const std::size_t limit = 2 * s.size() + 16;  // moves: a safeguard, balancing needs far fewer
  std::size_t moves = 0;
  while (moves < limit) {
    const int from = heaviestPart(s);
    const Weight heavy = s.partWeight[std::size_t(from)];
    if (heavy <= s.maxWeight) return;
    const Move direct = bestMoveOut(s, from, kNoPart, s.maxWeight);
    if (direct.found) {
      s.move(direct.tile, direct.to);
      ++moves;
      continue;
    }
    const std::vector<int> path = pathToRoom(s, from);
    bool passed = !path.empty();
    for (std::size_t i = path.size(); passed && i-- > 1;) {
      const Move step = bestMoveOut(s, path[i - 1], path[i], std::numeric_limits<Weight>::max());
      passed = step.found;
      if (passed) {
        s.move(step.tile, step.to);
        ++moves;
      }
    }
    if (passed) continue;
    // Landing below `heavy` lowers the sum of squared part weights: this cannot cycle.
    const Move lighter = bestMoveOut(s, from, kNoPart, heavy - 1);
    if (!lighter.found) return;
    s.move(lighter.tile, lighter.to);
    ++moves;
  }
}

// Greedy boundary refinement: a tile moves to the neighbouring part that saves the most cut
// edges, when that saves some (or none but evens the weights), without breaking the bound.
void refine(State& s, int passes) {
  for (int pass = 0; pass < passes; ++pass) {
    s.pruneBoundary();
    std::size_t moves = 0;
    // By index: moves append newly exposed tiles, which this pass then visits too.
    for (std::size_t i = 0; i < s.boundary.size(); ++i) {
      const std::uint32_t v = s.boundary[i];
      if (!s.movable(v)) continue;
      const int from = s.part[v];
      s.connections(v);
      const Weight w = s.weightOf(v);
      int bestTo = kNoPart;
      Weight bestGain = 0, bestDestination = 0;
      for (const int to : s.touched) {
        if (to == from) continue;
        const Weight after = s.partWeight[std::size_t(to)] + w;
        if (after > s.maxWeight && after >= s.partWeight[std::size_t(from)]) continue;
        const Weight gain = s.link[std::size_t(to)] - s.inner[v];
        const Weight destination = s.partWeight[std::size_t(to)];
        if (bestTo == kNoPart || gain > bestGain || (gain == bestGain && destination < bestDestination)) {
          bestTo = to;
          bestGain = gain;
          bestDestination = destination;
        }
      }
      if (bestTo == kNoPart) continue;
      const bool evens = bestDestination + w < s.partWeight[std::size_t(from)];
      if ((bestGain > 0 || (bestGain == 0 && evens)) && s.keepsConnected(v)) {
        s.move(v, bestTo);
        ++moves;
      }
    }
    if (moves == 0) return;
  }
}

// Fiduccia-Mattheyses style passes for small graphs, where greedy moves stall in a local
// minimum: the best move of any unlocked boundary tile, even one that costs cut edges, is made
// and the tile locked, until kPatience moves in a row bring no improvement; then the moves
// after the best point are undone. Moves keep the bound (or lighten a part above it) and the
// parts connected. Passes repeat while they gain. Each tile's best move is cached and worked
// out again only when a neighbour moved or its destination filled up (a destination that
// gained room is not noticed until then: a heuristic either way).
void hillClimb(State& s, int passes) {
  constexpr int kPatience = 16;
  const std::size_t n = s.size();
  struct Best {
    Weight gain = 0;
    int to = kNoPart;  // kNoPart: no move within the bound
  };
  std::vector<Best> best(n);
  std::vector<char> dirty(n, 1), locked(n, 0);
  const auto fits = [&](std::uint32_t v, int to) {
    const Weight after = s.partWeight[std::size_t(to)] + s.weightOf(v);
    return after <= s.maxWeight || after < s.partWeight[std::size_t(s.part[v])];
  };
  const auto work = [&](std::uint32_t v) {
    s.connections(v);
    Best b;
    for (const int to : s.touched) {
      if (to == s.part[v] || !fits(v, to)) continue;
      const Weight gain = s.link[std::size_t(to)] - s.inner[v];
      if (b.to == kNoPart || gain > b.gain ||
          (gain == b.gain && s.partWeight[std::size_t(to)] < s.partWeight[std::size_t(b.to)])) {
        b = {gain, to};
      }
    }
    best[v] = b;
    dirty[v] = 0;
  };
  struct Done {
    std::uint32_t tile;
    int from;
  };
  std::vector<Done> done;
  for (int pass = 0; pass < passes; ++pass) {
    std::fill(locked.begin(), locked.end(), 0);
    std::fill(dirty.begin(), dirty.end(), 1);
    done.clear();
    Weight total = 0, bestTotal = 0;
    std::size_t bestLength = 0;
    int sinceBest = 0;
    s.pruneBoundary();
    while (sinceBest < kPatience) {
      int chosen = kNoPart;
      for (const std::uint32_t v : s.boundary) {
        if (locked[v] || !s.movable(v)) continue;
        if (dirty[v] || (best[v].to != kNoPart && !fits(v, best[v].to))) work(v);
        const Best& b = best[v];
        if (b.to == kNoPart) continue;
        if (chosen == kNoPart || b.gain > best[std::size_t(chosen)].gain ||
            (b.gain == best[std::size_t(chosen)].gain && v < std::uint32_t(chosen))) {
          chosen = int(v);
        }
      }
      if (chosen == kNoPart) break;
      const auto v = std::uint32_t(chosen);
      locked[v] = 1;  // moved, or would cut its part: not again this pass
      if (!s.keepsConnected(v)) continue;
      done.push_back({v, s.part[v]});
      total += best[v].gain;
      s.move(v, best[v].to);
      for (std::uint32_t e = s.graph->offsets[v]; e < s.graph->offsets[v + 1]; ++e) dirty[s.graph->neighbours[e]] = 1;
      if (total > bestTotal) {
        bestTotal = total;
        bestLength = done.size();
        sinceBest = 0;
      } else {
        ++sinceBest;
      }
    }
    for (std::size_t i = done.size(); i-- > bestLength;) s.move(done[i].tile, done[i].from);
    if (bestTotal <= 0) return;
  }
}

// Hop distances from the given tiles (multi-source breadth-first search).
std::vector<std::uint32_t> hopsFrom(const TileGraph& g, const std::vector<std::uint32_t>& sources) {
  constexpr auto kFar = std::numeric_limits<std::uint32_t>::max();
  std::vector<std::uint32_t> hops(g.tileCount(), kFar);
  std::vector<std::uint32_t> queue;
  for (const auto s : sources) {
    hops[s] = 0;
    queue.push_back(s);
  }
  for (std::size_t head = 0; head < queue.size(); ++head) {
    const std::uint32_t v = queue[head];
    for (std::uint32_t e = g.offsets[v]; e < g.offsets[v + 1]; ++e) {
      const std::uint32_t u = g.neighbours[e];
      if (hops[u] == kFar) {
        hops[u] = hops[v] + 1;
        queue.push_back(u);
      }
    }
  }
  return hops;
}

// Grows one region per part from its seed (kNoPart: no tile for it): the lightest region with a
// frontier takes the frontier tile that scores best (then the lowest): the one most connected
// to it, or with `compact`, the one adding the least boundary (2 x link - the tile's degree).
// Each region keeps its frontier in a max-heap; scores only grow, so stale entries are skipped.
void grow(State& s, const std::vector<int>& seedOf, bool compact) {
  const TileGraph& g = *s.graph;
  const std::size_t n = s.size();
  struct Candidate {
    Weight score;
    std::uint32_t tile;
  };
  const auto lower = [](const Candidate& a, const Candidate& b) {
    return a.score < b.score || (a.score == b.score && a.tile > b.tile);
  };
  std::vector<Weight> degree(n, 0);
  if (compact)
    for (std::uint32_t v = 0; v < n; ++v)
      for (std::uint32_t e = g.offsets[v]; e < g.offsets[v + 1]; ++e) degree[v] += g.edgeWeight[e];
  std::vector<Weight> regionWeight(std::size_t(s.parts), 0);
  std::vector<Weight> link(std::size_t(s.parts) * n, 0);
  std::vector<std::vector<Candidate>> frontier(std::size_t(s.parts));
  std::vector<int> assigned(n, kNoPart);
  const auto score = [&](int p, std::uint32_t u) {
    const Weight l = link[std::size_t(p) * n + u];
    return compact ? 2 * l - degree[u] : l;
  };
  std::size_t left = n;
  const auto take = [&](std::uint32_t v, int p) {
    assigned[v] = p;
    regionWeight[std::size_t(p)] += s.weightOf(v);
    --left;
    for (std::uint32_t e = g.offsets[v]; e < g.offsets[v + 1]; ++e) {
      const std::uint32_t u = g.neighbours[e];
      if (assigned[u] != kNoPart) continue;
      link[std::size_t(p) * n + u] += g.edgeWeight[e];
      frontier[std::size_t(p)].push_back({score(p, u), u});
      std::push_heap(frontier[std::size_t(p)].begin(), frontier[std::size_t(p)].end(), lower);
    }
  };
  const auto top = [&](int p) -> const Candidate* {
    auto& f = frontier[std::size_t(p)];
    while (!f.empty() && (assigned[f.front().tile] != kNoPart || score(p, f.front().tile) != f.front().score)) {
      std::pop_heap(f.begin(), f.end(), lower);
      f.pop_back();
    }
    return f.empty() ? nullptr : &f.front();
  };
  for (int p = 0; p < s.parts; ++p)
    if (seedOf[std::size_t(p)] != kNoPart) take(std::uint32_t(seedOf[std::size_t(p)]), p);
  while (left > 0) {
    int grower = kNoPart;
    for (int p = 0; p < s.parts; ++p) {
      if (!top(p)) continue;
      if (grower == kNoPart || regionWeight[std::size_t(p)] < regionWeight[std::size_t(grower)]) grower = p;
    }
    if (grower == kNoPart) {  // a surface is connected; kept for a graph that is not
      for (std::uint32_t v = 0; v < n; ++v)
        if (assigned[v] == kNoPart) take(v, 0);
      break;
    }
    take(top(grower)->tile, grower);
  }
  s.part = std::move(assigned);
  s.recount();
}

// Joins the piece of fixed tile t (of part p) to the rest of p while that piece is lighter than
// the rest: a shortest corridor of tiles (none of them fixed) from the piece to another piece of
// p goes to p. The corridor's tiles leave their parts, which may leave pieces of those behind
// (mergeFragments gives such pieces away).
void connect(State& s, std::uint32_t t, int p) {
  const TileGraph& g = *s.graph;
  const std::size_t n = s.size();
  for (int round = 0; round < s.parts; ++round) {  // each round joins one more piece
    std::vector<int> from(n, kNoPart - 1);         // kNoPart - 1: not reached
    std::vector<std::uint32_t> queue{t};
    from[t] = kNoPart;
    Weight pieceWeight = 0;
    for (std::size_t head = 0; head < queue.size(); ++head) {  // t's piece
      const std::uint32_t v = queue[head];
      pieceWeight += s.weightOf(v);
      for (std::uint32_t e = g.offsets[v]; e < g.offsets[v + 1]; ++e) {
        const std::uint32_t u = g.neighbours[e];
        if (s.part[u] == p && from[u] == kNoPart - 1) {
          from[u] = kNoPart;
          queue.push_back(u);
        }
      }
    }
    if (2 * pieceWeight >= s.partWeight[std::size_t(p)]) return;
    // Breadth-first out of the piece, through tiles of other parts, to a tile of p.
    std::uint32_t reached = 0;
    bool found = false;
    for (std::size_t head = 0; head < queue.size() && !found; ++head) {
      const std::uint32_t v = queue[head];
      for (std::uint32_t e = g.offsets[v]; e < g.offsets[v + 1] && !found; ++e) {
        const std::uint32_t u = g.neighbours[e];
        if (from[u] != kNoPart - 1) continue;
        if (s.part[u] == p) {
          from[u] = int(v);
          reached = u;
          found = true;
        } else if (!s.fixed[u]) {
          from[u] = int(v);
          queue.push_back(u);
        }
      }
    }
    if (!found) return;
    for (int v = from[reached]; v != kNoPart && s.part[std::size_t(v)] != p; v = from[std::size_t(v)])
      s.move(std::uint32_t(v), p);
  }
}

// The connected pieces of every part: a label per tile, each piece's part, weight and tiles.
struct Pieces {
  std::vector<int> label;
  std::vector<int> part;
  std::vector<Weight> weight;
  std::vector<std::uint32_t> tiles;  // grouped by piece: piece i's are tiles[first[i] .. first[i+1])
  std::vector<std::uint32_t> first;
  std::vector<int> heaviest;  // of each part (kNoPart: no tiles)
  std::size_t count() const { return part.size(); }
};

Pieces findPieces(const State& s) {
  const TileGraph& g = *s.graph;
  Pieces pieces;
  pieces.label.assign(s.size(), kNoPart);
  pieces.heaviest.assign(std::size_t(s.parts), kNoPart);
  pieces.tiles.reserve(s.size());
  for (std::uint32_t start = 0; start < s.size(); ++start) {
    if (pieces.label[start] != kNoPart) continue;
    const int id = int(pieces.count());
    const int p = s.part[start];
    pieces.part.push_back(p);
    pieces.first.push_back(std::uint32_t(pieces.tiles.size()));
    pieces.label[start] = id;
    pieces.tiles.push_back(start);
    Weight w = 0;
    for (std::size_t head = pieces.first.back(); head < pieces.tiles.size(); ++head) {
      const std::uint32_t v = pieces.tiles[head];
      w += s.weightOf(v);
      for (std::uint32_t e = g.offsets[v]; e < g.offsets[v + 1]; ++e) {
        const std::uint32_t u = g.neighbours[e];
        if (pieces.label[u] == kNoPart && s.part[u] == p) {
          pieces.label[u] = id;
          pieces.tiles.push_back(u);
        }
      }
    }
    pieces.weight.push_back(w);
    int& best = pieces.heaviest[std::size_t(p)];
    if (best == kNoPart || w > pieces.weight[std::size_t(best)]) best = id;
  }
  pieces.first.push_back(std::uint32_t(pieces.tiles.size()));
  return pieces;
}

// Joins each fixed tile's piece to the heaviest piece of its part (connect), then gives every
// other piece of a part but the heaviest to the neighbouring part it shares the most edges with.
void mergeFragments(State& s) {
  const TileGraph& g = *s.graph;
  const auto nonEmpty = std::size_t(std::count_if(s.partTiles.begin(), s.partTiles.end(), [](auto t) { return t > 0; }));
  Pieces pieces = findPieces(s);
  // A corridor may cross an earlier one: a few rounds.
  for (int round = 0; round < 3 && pieces.count() > nonEmpty; ++round) {
    bool joined = false;
    for (std::uint32_t v = 0; v < s.size(); ++v) {
      if (!s.fixed[v] || pieces.heaviest[std::size_t(s.part[v])] == pieces.label[v]) continue;
      connect(s, v, s.part[v]);
      joined = true;
    }
    if (!joined) break;
    pieces = findPieces(s);
  }
  if (pieces.count() == nonEmpty) return;  // one piece per part
  for (std::size_t id = 0; id < pieces.count(); ++id) {
    const int p = pieces.part[id];
    if (pieces.heaviest[std::size_t(p)] == int(id)) continue;
    const auto begin = pieces.tiles.begin() + pieces.first[id], end = pieces.tiles.begin() + pieces.first[id + 1];
    if (std::any_of(begin, end, [&](std::uint32_t v) { return s.fixed[v] != 0; })) continue;  // no way to join it
    std::vector<Weight> shared(std::size_t(s.parts), 0);
    for (auto it = begin; it != end; ++it)
      for (std::uint32_t e = g.offsets[*it]; e < g.offsets[*it + 1]; ++e)
        if (s.part[g.neighbours[e]] != p) shared[std::size_t(s.part[g.neighbours[e]])] += g.edgeWeight[e];
    const int to = int(std::max_element(shared.begin(), shared.end()) - shared.begin());
    if (shared[std::size_t(to)] == 0) continue;
    for (auto it = begin; it != end; ++it) s.move(*it, to);
  }
}

Weight balanceBound(std::uint64_t total, int parts) {
  const double bound = double(total) * (1.0 + kMaxImbalance) / double(parts);
  // Just under the bound, so that the reported imbalance (a quotient of doubles) stays within it.
  return Weight(std::floor(bound * (1.0 - 1e-12)));
}

// The graphs of every depth, each tile's parent and each part's point-of-interest tile at the
// deepest depth (kNoPart for none): what one plan works from.
struct Levels {
  const std::vector<TileGraph>& graphs;
  const std::vector<std::vector<std::uint32_t>>& parents;
  const std::vector<int>& interestOf;
  int parts;
  int deepest() const { return int(graphs.size()) - 1; }

  // Depth d's index of the tile holding tile t of the deepest graph.
  std::uint32_t ancestor(std::uint32_t t, int d) const {
    const protocol::TileId& tile = graphs.back().tiles[t];
    const int shift = deepest() - d;
    return graphs[std::size_t(d)].indexOf({tile.root, d, tile.row >> shift, tile.col >> shift});
  }

  // Each part's fixed tile at depth d (the ancestor of its point-of-interest tile), or kNoPart
  // where a lower part's ancestor is the same tile.
  std::vector<int> fixedAt(int d) const {
    std::vector<int> tiles(interestOf.size(), kNoPart);
    std::vector<char> claimed(graphs[std::size_t(d)].tileCount(), 0);
    for (std::size_t p = 0; p < interestOf.size(); ++p) {
      if (interestOf[p] == kNoPart) continue;
      const std::uint32_t t = ancestor(std::uint32_t(interestOf[p]), d);
      if (claimed[t]) continue;
      claimed[t] = 1;
      tiles[p] = int(t);
    }
    return tiles;
  }

  // Each part's point-of-interest tile's ancestor at depth d, claimed or not (kNoPart: none).
  std::vector<int> wantedAt(int d) const {
    std::vector<int> tiles(interestOf.size(), kNoPart);
    for (std::size_t p = 0; p < interestOf.size(); ++p)
      if (interestOf[p] != kNoPart) tiles[p] = int(ancestor(std::uint32_t(interestOf[p]), d));
    return tiles;
  }

  // The bound at depth d: the target at the deepest depth; coarser depths may exceed it by up
  // to one of their tiles (finer ones even that out).
  Weight boundAt(int d) const {
    const TileGraph& g = graphs[std::size_t(d)];
    const std::uint64_t total = g.totalWeight();
    const Weight bound = balanceBound(total, parts);
    if (d == deepest()) return bound;
    const Weight maxTile = Weight(*std::max_element(g.weight.begin(), g.weight.end()));
    return std::max(bound, Weight(total / std::uint64_t(parts)) + maxTile);
  }
};

// Pins each part's fixed tile, balances and refines; at the deepest depth also merges
// fragments (and balances and refines after that).
void settle(State& s, const Levels& levels, int d) {
  const std::vector<int> fixedTiles = levels.fixedAt(d);
  for (int p = 0; p < levels.parts; ++p) {
    const int t = fixedTiles[std::size_t(p)];
    if (t == kNoPart) continue;
    // Usually already there (its parent was pinned to p one depth up); not where p's point of
    // interest shared a coarser tile with a lower part's.
    s.fixed[std::size_t(t)] = 1;
    if (s.part[std::size_t(t)] == p) continue;
    s.move(std::uint32_t(t), p);
    connect(s, std::uint32_t(t), p);
  }
  balance(s);
  refine(s, kRefinePasses);
  if (s.size() <= kHillClimbTiles) hillClimb(s, kHillClimbPasses);
  if (d == levels.deepest()) {
    mergeFragments(s);
    balance(s);
    refine(s, kRefinePasses);
    mergeFragments(s);
    balance(s);
  }
}

// Grows the regions at a coarse depth: fixed tiles seed their parts; a part whose point of
// interest shares a tile with a lower part's starts beside that tile (when one is free), the
// other parts as far from every seed as the graph allows.
State growAt(const Levels& levels, int coarse, bool compact) {
  const TileGraph& g = levels.graphs[std::size_t(coarse)];
  std::vector<int> seeds = levels.fixedAt(coarse);
  const std::vector<int> wanted = levels.wantedAt(coarse);
  std::vector<char> taken(g.tileCount(), 0);
  std::vector<std::uint32_t> placed;
  for (const int t : seeds) {
    if (t == kNoPart) continue;
    taken[std::size_t(t)] = 1;
    placed.push_back(std::uint32_t(t));
  }
  for (int p = 0; p < levels.parts; ++p) {
    if (seeds[std::size_t(p)] != kNoPart || wanted[std::size_t(p)] == kNoPart) continue;
    const std::uint32_t shared = std::uint32_t(wanted[std::size_t(p)]);
    int beside = kNoPart;
    std::uint32_t besideWeight = 0;
    for (std::uint32_t e = g.offsets[shared]; e < g.offsets[shared + 1]; ++e) {
      if (taken[g.neighbours[e]] || g.edgeWeight[e] <= besideWeight) continue;
      beside = int(g.neighbours[e]);
      besideWeight = g.edgeWeight[e];
    }
    if (beside == kNoPart) continue;
    seeds[std::size_t(p)] = beside;
    taken[std::size_t(beside)] = 1;
    placed.push_back(std::uint32_t(beside));
  }
  for (int p = 0; p < levels.parts; ++p) {
    if (seeds[std::size_t(p)] != kNoPart || placed.size() >= g.tileCount()) continue;  // more parts than tiles
    std::uint32_t far = 0;
    if (!placed.empty()) {
      const auto hops = hopsFrom(g, placed);
      far = std::uint32_t(std::max_element(hops.begin(), hops.end()) - hops.begin());
    }
    seeds[std::size_t(p)] = int(far);
    taken[far] = 1;
    placed.push_back(far);
  }
  State s(g, levels.parts, levels.boundAt(coarse));
  grow(s, seeds, compact);
  settle(s, levels, coarse);
  return s;
}

// The assignment one depth finer: each tile in its parent's part, then settled.
State descend(const State& coarse, const Levels& levels, int d) {
  const TileGraph& g = levels.graphs[std::size_t(d)];
  State s(g, levels.parts, levels.boundAt(d));
  for (std::uint32_t v = 0; v < g.tileCount(); ++v) s.part[v] = coarse.part[levels.parents[std::size_t(d)][v]];
  s.recount();
  settle(s, levels, d);
  return s;
}

}  // namespace

PartitionPlanner::PartitionPlanner(int level)
    : level_(level), tileDepth_(0), grid_(level) {  // TetraGrid checks the level
  tileDepth_ = protocol::planningTileDepth(level);
  graphs_.resize(std::size_t(tileDepth_) + 1);
  parents_.resize(std::size_t(tileDepth_) + 1);
  graphs_.back() = buildTileGraph(level, tileDepth_);
  for (int d = tileDepth_; d > 0; --d) {
    graphs_[std::size_t(d) - 1] = parentGraph(graphs_[std::size_t(d)]);
    parents_[std::size_t(d)] = parentIndices(graphs_[std::size_t(d)]);
  }
}

std::uint32_t PartitionPlanner::tileOf(const PointOfInterest& interest) const {
  const protocol::DistinctId node = nearestNode(grid_, interest.level, interest.face, {1.0 / 3, 1.0 / 3, 1.0 / 3});
  return graph().indexOf(protocol::TileTree(grid_).ownerAt(tileDepth_, node));
}

protocol::PartitionPlan PartitionPlanner::plan(std::span<const protocol::PeerId> actors,
                                               std::span<const PointOfInterest> interests) const {
  const auto start = Clock::now();
  if (!interests.empty() && interests.size() != actors.size()) {
    throw std::invalid_argument("partition planner: " + std::to_string(interests.size()) + " points of interest for " +
                                std::to_string(actors.size()) + " actors (give one per actor, or none)");
  }
  std::vector<std::size_t> order(actors.size());
  std::iota(order.begin(), order.end(), std::size_t(0));
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return actors[a] < actors[b]; });
  protocol::PartitionPlan result;
  result.level = level_;
  result.tileDepth = tileDepth_;
  for (std::size_t i = 0; i < order.size(); ++i) {
    const protocol::PeerId id = actors[order[i]];
    if (id == 0) throw std::invalid_argument("partition planner: actor ids must be non-zero peer ids, got 0");
    if (i > 0 && id == result.actors.back()) {
      throw std::invalid_argument("partition planner: actor " + std::to_string(id) + " is listed twice");
    }
    result.actors.push_back(id);
  }
  const int k = int(result.actors.size());
  // Each part's point-of-interest tile at the planning depth (the lower peer id keeps a shared one).
  std::vector<std::optional<std::uint32_t>> interestTile(static_cast<std::size_t>(k));
  if (!interests.empty()) {
    std::vector<char> claimed(graph().tileCount(), 0);
    for (std::size_t p = 0; p < order.size(); ++p) {
      std::uint32_t tile = 0;
      try {
        tile = tileOf(interests[order[p]]);
      } catch (const std::invalid_argument& e) {
        throw std::invalid_argument("partition planner: point of interest of actor " +
                                    std::to_string(result.actors[p]) + ": " + e.what());
      }
      if (!claimed[tile]) {
        claimed[tile] = 1;
        interestTile[p] = tile;
      }
    }
  }
  if (k == 0) {
    result.planningMs = std::chrono::duration<double, std::milli>(Clock::now() - start).count();
    return result;
  }

  std::vector<int> part;
  if (k == 1) {
    part.assign(graph().tileCount(), 0);
  } else {
    std::vector<int> interestOf(std::size_t(k), kNoPart);
    for (int p = 0; p < k; ++p)
      if (interestTile[std::size_t(p)]) interestOf[std::size_t(p)] = int(*interestTile[std::size_t(p)]);
    // Tries both growth rules from each of three coarse depths, from the shallowest with a tile
    // per part, and keeps the try with the fewest cut edges a few depths down, where the
    // regions' shapes are settled but the fine depths, which cost the most, are still ahead.
    const Levels levels{graphs_, parents_, interestOf, k};
    int shallowest = 0;
    while (shallowest < tileDepth_ && graphs_[std::size_t(shallowest)].tileCount() < std::size_t(k)) ++shallowest;
    int select = std::min(tileDepth_, shallowest + kSelectDepthsDown);
    while (select > shallowest && graphs_[std::size_t(select)].tileCount() > kHillClimbTiles) --select;
    std::optional<State> best;
    std::optional<protocol::PartitionFigures> bestFigures;
    for (int c = shallowest; c <= std::min(select, shallowest + kTries - 1); ++c) {
      for (const bool compact : {false, true}) {
        State s = growAt(levels, c, compact);
        for (int d = c + 1; d <= select; ++d) s = descend(s, levels, d);
        const protocol::PartitionFigures f = evaluate(graphs_[std::size_t(select)], s.part, k);
        if (!bestFigures || f.cutEdges < bestFigures->cutEdges ||
            (f.cutEdges == bestFigures->cutEdges && f.imbalance < bestFigures->imbalance)) {
          bestFigures = f;
          best.emplace(std::move(s));
        }
      }
    }
    for (int d = select + 1; d <= tileDepth_; ++d) best.emplace(descend(*best, levels, d));
    part = std::move(best->part);
  }

  result.owners.resize(part.size());
  for (std::size_t i = 0; i < part.size(); ++i) result.owners[i] = result.actors[std::size_t(part[i])];
  result.figures = evaluate(graph(), part, k);
  result.planningMs = std::chrono::duration<double, std::milli>(Clock::now() - start).count();
  return result;
}

protocol::PartitionPlan planPartition(int level, std::span<const protocol::PeerId> actors,
                                      std::span<const PointOfInterest> interests) {
  return PartitionPlanner(level).plan(actors, interests);
}

}  // namespace membrane::planner
