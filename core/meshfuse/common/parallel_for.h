// Work split into pieces that may run in parallel, without the geometry depending on a
// threading library: the engine passes a ParallelFor made of TBB (engine::parallelFor), and
// an empty one runs the pieces one after the other on the calling thread. Callers give each
// piece its own output and combine them in piece order, so the result does not depend on how
// the pieces were run.
#pragma once

#include <cstddef>
#include <functional>
#include <utility>

namespace meshfuse {

// Calls piece(k) once for every k in [0, pieces) and returns when all are done.
using ParallelFor = std::function<void(size_t pieces, const std::function<void(size_t)>& piece)>;

inline void forPieces(const ParallelFor& parallel, size_t pieces,
                      const std::function<void(size_t)>& piece) {
  if (parallel && pieces > 1) {
    parallel(pieces, piece);
  } else {
    for (size_t k = 0; k < pieces; ++k) piece(k);
  }
}

// How many pieces to cut `items` into: 1 without parallelism (no piece outputs to combine), else
// enough for the threads to share the work, each of at least `min_items` (at most 64).
inline size_t piecesFor(const ParallelFor& parallel, size_t items, size_t min_items) {
  if (!parallel || min_items == 0) return 1;
  const size_t n = items / min_items;
  return n < 1 ? 1 : (n > 64 ? 64 : n);
}

// [begin, end) of piece k when `count` items are cut into `pieces` pieces of nearly equal size.
inline std::pair<size_t, size_t> pieceRange(size_t count, size_t pieces, size_t k) {
  return {count * k / pieces, count * (k + 1) / pieces};
}

}  // namespace meshfuse
