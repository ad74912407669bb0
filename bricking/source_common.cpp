// SPDX-License-Identifier: MIT
#include "bricking/source_common.h"

#include "core/error.h"

#include <unistd.h>
#include <zlib.h>

#include <algorithm>
#include <cmath>
#include <cstring>

namespace brickcast {

void ConversionLoss::add(double source, float stored)
{
    if (double(stored) == source || (std::isnan(source) && std::isnan(stored))) return;
    ++inexactVoxels;
    maxError = std::max(maxError, std::fabs(double(stored) - source));
}

}  // namespace brickcast

namespace brickcast::detail {

namespace {

/// One sample of type T from unaligned bytes, as a double (exact for every sample type).
template <typename T>
double load(const std::uint8_t* p)
{
    T x;
    std::memcpy(&x, p, sizeof x);
    return double(x);
}

}  // namespace

std::size_t sampleSize(SampleType t)
{
    switch (t) {
    case SampleType::U8:
    case SampleType::I8: return 1;
    case SampleType::U16:
    case SampleType::I16: return 2;
    case SampleType::U32:
    case SampleType::I32:
    case SampleType::F32: return 4;
    case SampleType::F64: return 8;
    }
    return 1;
}

ValueType storeType(SampleType t)
{
    return t == SampleType::U8 ? ValueType::U8 : t == SampleType::U16 ? ValueType::U16 : ValueType::F32;
}

void toFloat(SampleType t, bool swap, std::uint8_t* in, std::size_t n, float* out,
             ConversionLoss& loss, const Scaling* scaling)
{
    const std::size_t size = sampleSize(t);
    for (std::size_t i = 0; i < n; ++i) {
        std::uint8_t* p = in + i * size;
        if (swap && size > 1) std::reverse(p, p + size);
        // Each sample as a double first (exact for every type here), scaled there when asked, and
        // rounded to float once.
        double v = 0;
        switch (t) {
            case SampleType::U8:
                v = load<std::uint8_t>(p);
                break;
            case SampleType::I8:
                v = load<std::int8_t>(p);
                break;
            case SampleType::U16:
                v = load<std::uint16_t>(p);
                break;
            case SampleType::I16:
                v = load<std::int16_t>(p);
                break;
            case SampleType::U32:
                v = load<std::uint32_t>(p);
                break;
            case SampleType::I32:
                v = load<std::int32_t>(p);
                break;
            case SampleType::F32:
                v = load<float>(p);
                break;
            case SampleType::F64:
                v = load<double>(p);
                break;
        }
        if (scaling) v = scaling->slope * v + scaling->intercept;
        out[i] = float(v);
        loss.add(v, out[i]);
    }
}

VoxelStream::VoxelStream(std::FILE* file, bool gzip, std::string name) : mFile(file), mName(std::move(name))
{
    if (gzip) {
        long pos = std::ftell(file);
        int fd = dup(fileno(file));
        if (fd < 0 || lseek(fd, pos, SEEK_SET) < 0) throw IoError(mName + ": cannot reopen the data for gzip decoding");
        mGz = gzdopen(fd, "rb");
        if (!mGz) throw IoError(mName + ": cannot start gzip decoding");
    }
}

VoxelStream::~VoxelStream()
{
    if (mGz) gzclose(static_cast<gzFile>(mGz));
    if (mFile) std::fclose(mFile);
}

void VoxelStream::read(void* out, std::size_t bytes)
{
    std::size_t got = 0;
    auto* dst = static_cast<std::uint8_t*>(out);
    while (got < bytes) {
        std::size_t want = std::min<std::size_t>(bytes - got, 1u << 30);
        long n;
        if (mGz) n = gzread(static_cast<gzFile>(mGz), dst + got, unsigned(want));
        else n = long(std::fread(dst + got, 1, want, mFile));
        if (n <= 0)
            throw FormatError(mName + ": data ends early (" + std::to_string(got) + " of " + std::to_string(bytes) +
                              " bytes of this slab read)");
        got += std::size_t(n);
    }
}

}  // namespace brickcast::detail
