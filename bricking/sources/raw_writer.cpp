// SPDX-License-Identifier: MIT
#include "sources/raw_writer.h"

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/interrupt.h"
#include "core/progress.h"

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <vector>

namespace brickcast {

namespace {

/// @p values as @p type, little endian, into @p out.
void encode(const float* values, std::size_t n, ValueType type, std::vector<char>& out)
{
    out.clear();
    out.reserve(n * valueTypeSize(type));
    for (std::size_t i = 0; i < n; ++i) {
        std::uint32_t v;
        std::size_t bytes;
        if (type == ValueType::F32) {
            std::memcpy(&v, &values[i], 4);
            bytes = 4;
        } else {
            v = std::uint32_t(roundToType(type, values[i]));
            bytes = valueTypeSize(type);
        }
        for (std::size_t b = 0; b < bytes; ++b) out.push_back(char((v >> (8 * b)) & 0xff));
    }
}

}  // namespace

RawWriteReport writeRaw(SliceSource& source, const std::string& path,
                        const RawWriteOptions& options)
{
    const auto t0 = std::chrono::steady_clock::now();
    RawWriteReport rep;
    rep.source = source.description();
    rep.dims = source.dims();
    rep.type = source.type();
    rep.spacing = source.spacing();
    const Dims& d = rep.dims;
    checkedVoxelCount(d, valueTypeSize(rep.type), source.description());
    if (std::filesystem::exists(path) && !std::filesystem::is_directory(path) && !options.force)
        throw ValueError(path + ": already exists (pass --force to replace it)");

    const std::size_t slice = d.x * d.y;
    const std::size_t slab =
        std::clamp<std::size_t>(options.slabBytes / (slice * sizeof(float)), 1, d.z);
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    writeAtomically(path, [&](const std::string& tmp) {
        std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
        if (!out) throw IoError(path + ": cannot write" + writeFailureReason(errno));
        std::vector<float> values(slice * slab);
        std::vector<char> bytes;
        Progress shown("convert: writing " + path, "slices", d.z, options.progress);
        for (std::size_t z = 0; z < d.z; z += slab) {
            checkInterrupt();
            const std::size_t n = std::min(slab, d.z - z);
            source.readSlab(z, n, values.data());
            for (std::size_t i = 0; i < n * slice; ++i) {
                const double v = values[i];
                if (!std::isfinite(v)) {
                    ++rep.nonFinite;
                    continue;
                }
                lo = std::min(lo, v);
                hi = std::max(hi, v);
            }
            encode(values.data(), n * slice, rep.type, bytes);
            errno = 0;
            out.write(bytes.data(), std::streamsize(bytes.size()));
            if (!out) throw IoError(path + ": cannot write" + writeFailureReason(errno));
            rep.bytes += bytes.size();
            shown.update(z + n);
        }
        out.close();
        if (!out) throw IoError(path + ": cannot write" + writeFailureReason(errno));
        shown.finish();
    });
    if (lo <= hi) rep.valueMin = lo, rep.valueMax = hi;
    rep.loss = source.loss();
    rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return rep;
}

}  // namespace brickcast
