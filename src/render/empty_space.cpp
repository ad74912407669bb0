// SPDX-License-Identifier: MIT
#include "render/empty_space.h"

#include "core/error.h"

#include "shaders/raycast_layout.h"

#include <algorithm>
#include <limits>

namespace brickcast {

bool transparentOver(const TransferFunction& tf, const RenderSettings& s, double lo, double hi)
{
    if (s.effects.isoSurface && lo <= s.iso.value && s.iso.value <= hi) return false;
    const TfSample m = tf.maxOver(lo, hi);
    return m.absorption == 0 && m.emission[0] == 0 && m.emission[1] == 0 && m.emission[2] == 0;
}

std::vector<std::uint32_t> BlockRanges::reach(const TransferFunction& tf, const RenderSettings& s,
                                              std::size_t* emptyCount, double widen) const
{
    std::vector<bool> empty(min.size());
    std::size_t count = 0;
    for (std::size_t k = 0; k < min.size(); ++k) {
        empty[k] = transparentOver(tf, s, min[k] - widen, max[k] + widen);
        count += empty[k] ? 1 : 0;
    }
    if (emptyCount) *emptyCount = count;
    return leapWords(empty, blocks);
}

std::vector<std::uint32_t> leapWords(const std::vector<bool>& empty, glm::ivec3 dims)
{
    std::vector<bool> visible(empty.size());
    for (std::size_t k = 0; k < empty.size(); ++k) visible[k] = !empty[k];
    std::vector<std::uint32_t> words = chessboardDistance(empty, dims);
    const std::vector<std::uint32_t> leap = chessboardDistance(visible, dims);
    for (std::size_t k = 0; k < empty.size(); ++k)
        if (empty[k]) words[k] = BC_BLOCK_EMPTY | leap[k];
    return words;
}

std::vector<std::uint32_t> chessboardDistance(const std::vector<bool>& seed, glm::ivec3 dims)
{
    // A forward and a backward raster pass over the 26 neighbours are exact for the chessboard
    // distance (unit steps along every neighbour direction).
    const int nx = dims.x, ny = dims.y, nz = dims.z;
    BC_CHECK_EQ(seed.size(), std::size_t(nx) * std::size_t(ny) * std::size_t(nz));
    std::vector<std::uint32_t> d(seed.size());
    bool any = false;
    for (std::size_t k = 0; k < seed.size(); ++k) {
        d[k] = seed[k] ? 0u : BlockRanges::kUnbounded;
        any = any || seed[k];
    }
    if (!any) return d;
    auto at = [&](int x, int y, int z) -> std::uint32_t& { return d[std::size_t(x) + std::size_t(nx) * (std::size_t(y) + std::size_t(ny) * std::size_t(z))]; };
    auto pass = [&](int sign) {
        for (int i = 0; i < nx * ny * nz; ++i) {
            const int j = sign > 0 ? i : nx * ny * nz - 1 - i;
            const int x = j % nx, y = (j / nx) % ny, z = j / (nx * ny);
            std::uint32_t& v = at(x, y, z);
            // The neighbours this pass has already visited: before (x, y, z) in raster order.
            for (int dz = -1; dz <= 0; ++dz)
                for (int dy = -1; dy <= 1; ++dy)
                    for (int dx = -1; dx <= 1; ++dx) {
                        if (dz == 0 && (dy > 0 || (dy == 0 && dx >= 0))) continue;
                        const int cx = x + sign * dx, cy = y + sign * dy, cz = z + sign * dz;
                        if (cx < 0 || cy < 0 || cz < 0 || cx >= nx || cy >= ny || cz >= nz) continue;
                        v = std::min(v, at(cx, cy, cz) + 1);
                    }
        }
    };
    pass(1);
    pass(-1);
    return d;
}

namespace {

/// The blocks whose range voxel @p i of an axis belongs to: its own, and the neighbour whose face
/// it lies beyond (the first and last voxel of a block are one beyond its neighbours' faces; a
/// voxel of a 1-voxel block is both).
int blocksOf(std::size_t i, int log2Size, int nBlocks, int out[3])
{
    const int b = int(i >> log2Size);
    const std::size_t size = std::size_t(1) << log2Size;
    int n = 0;
    out[n++] = b;
    if (i % size == 0 && b > 0) out[n++] = b - 1;
    if (i % size == size - 1 && b + 1 < nBlocks) out[n++] = b + 1;
    return n;
}

template <typename T>
void accumulate(const T* data, const Dims& d, BlockRanges& r)
{
    const std::size_t size = std::size_t(1) << r.log2Size;
    const glm::ivec3 nb = r.blocks;
    for (std::size_t k = 0; k < d.z; ++k) {
        int bz[3];
        const int nz = blocksOf(k, r.log2Size, nb.z, bz);
        for (std::size_t j = 0; j < d.y; ++j) {
            int by[3];
            const int ny = blocksOf(j, r.log2Size, nb.y, by);
            const T* row = data + d.x * (j + d.y * k);
            for (int bx = 0; bx < nb.x; ++bx) {
                // This block's voxels along x and one beyond each face.
                const std::size_t x0 = std::size_t(bx) * size, x1 = std::min(d.x, x0 + size + 1);
                float lo = float(row[x0 > 0 ? x0 - 1 : 0]), hi = lo;
                for (std::size_t x = x0; x < x1; ++x) {
                    lo = std::min(lo, float(row[x]));
                    hi = std::max(hi, float(row[x]));
                }
                for (int a = 0; a < ny; ++a)
                    for (int c = 0; c < nz; ++c) {
                        const std::size_t b = std::size_t(bx) + std::size_t(nb.x) * (std::size_t(by[a]) + std::size_t(nb.y) * std::size_t(bz[c]));
                        r.min[b] = std::min(r.min[b], lo);
                        r.max[b] = std::max(r.max[b], hi);
                    }
            }
        }
    }
}

}  // namespace

BlockRanges blockRanges(const Volume& volume, int log2Size)
{
    BC_CHECK(log2Size >= 0 && log2Size <= 10);
    BlockRanges r;
    r.log2Size = log2Size;
    const Dims& d = volume.dims();
    const std::size_t size = std::size_t(1) << log2Size;
    r.blocks = glm::ivec3(int((d.x + size - 1) / size), int((d.y + size - 1) / size), int((d.z + size - 1) / size));
    const std::size_t n = std::size_t(r.blocks.x) * std::size_t(r.blocks.y) * std::size_t(r.blocks.z);
    r.min.assign(n, std::numeric_limits<float>::infinity());
    r.max.assign(n, -std::numeric_limits<float>::infinity());
    switch (volume.type()) {
        case ValueType::U8: accumulate(volume.bytes(), d, r); break;
        case ValueType::U16: accumulate(reinterpret_cast<const std::uint16_t*>(volume.bytes()), d, r); break;
        case ValueType::F32: accumulate(reinterpret_cast<const float*>(volume.bytes()), d, r); break;
    }
    return r;
}

}  // namespace brickcast
