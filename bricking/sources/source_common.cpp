// SPDX-License-Identifier: MIT
#include "sources/source_common.h"

#include "core/error.h"
#include "core/interrupt.h"

#include <sys/stat.h>
#include <unistd.h>
#include <zlib.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>

namespace brickcast {

void ConversionLoss::add(double source, float stored, std::uint64_t count)
{
    if (count == 0 || double(stored) == source || (std::isnan(source) && std::isnan(stored)))
        return;
    inexactVoxels += count;
    if (std::isinf(stored) && std::isfinite(source))
        overflowVoxels += count;
    else
        maxError = std::max(maxError, std::fabs(double(stored) - source));
}

}  // namespace brickcast

namespace brickcast::detail {

std::string counted(std::uint64_t n, const std::string& noun)
{
    return std::to_string(n) + " " + noun + (n == 1 || noun == "series" ? "" : "s");
}

std::vector<std::uint64_t> chooseVolume(const std::string& subject,
                                        std::initializer_list<VolumePick> picks,
                                        std::string& chosen)
{
    std::string held, with;
    int missing = 0;
    for (const VolumePick& p : picks)
        if (!p.given && p.n > 1) {
            held += (missing ? " and " : "") + counted(p.n, p.noun);
            with += std::string(missing++ ? " and " : "") + p.option + " (0 to " +
                    std::to_string(p.n - 1) + ")";
        }
    if (missing)
        throw FormatError(subject + " holds " + held + "; choose one" +
                          (missing > 1 ? " of each" : "") + " with " + with);
    std::vector<std::uint64_t> picked;
    for (const VolumePick& p : picks) {
        const std::uint64_t k = p.given.value_or(0);
        if (k >= p.n)
            throw FormatError(subject + " holds " + counted(p.n, p.noun) + ", so no " + p.noun +
                              " " + std::to_string(k) + " (" + p.option + " counts from 0)");
        if (p.n > 1)
            chosen += (chosen.empty() ? " (" : ", ") + std::string(p.noun) + " " +
                      std::to_string(k) + " of " + std::to_string(p.n);
        picked.push_back(k);
    }
    return picked;
}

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

bool exactInFloat(SampleType t)
{
    return t == SampleType::U8 || t == SampleType::I8 || t == SampleType::U16 ||
           t == SampleType::I16 || t == SampleType::F32;
}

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
        if (scaling) {
            v = scaling->slope * v + scaling->intercept;
            if (scaling->clipBelowZero && v < 0) v = 0;
        }
        out[i] = float(v);
        loss.add(v, out[i]);
    }
}

VoxelStream::VoxelStream(std::FILE* file, bool gzip, std::string name, Layout layout)
    : mFile(file), mName(std::move(name)), mLayout(layout)
{
    if (!gzip) {
        struct stat st {};
        mStart = ftello(file);
        mSeekable = mStart >= 0 && ::fstat(fileno(file), &st) == 0 && S_ISREG(st.st_mode);
    }
    if (gzip) {
        // zlib reads from its own descriptor, starting where the FILE stands.
        const off_t pos = ftello(file);
        const int fd = pos < 0 ? -1 : dup(fileno(file));
        if (fd >= 0 && lseek(fd, pos, SEEK_SET) >= 0) mGz = gzdopen(fd, "rb");
        if (!mGz) {
            if (fd >= 0) close(fd);
            std::fclose(file);
            throw IoError(mName + ": cannot start gzip decoding of the data");
        }
    }
}

VoxelStream::~VoxelStream()
{
    if (mGz) gzclose(static_cast<gzFile>(mGz));
    if (mFile) std::fclose(mFile);
}

std::size_t VoxelStream::readSome(std::uint8_t* out, std::size_t bytes)
{
    std::size_t got = 0;
    while (got < bytes) {
        const std::size_t want = std::min<std::size_t>(bytes - got, 1u << 30);
        const long n = mGz ? gzread(static_cast<gzFile>(mGz), out + got, unsigned(want))
                           : long(std::fread(out + got, 1, want, mFile));
        if (n < 0 || (n == 0 && !mGz && std::ferror(mFile))) {
            int code = 0;
            const std::string why = mGz ? std::string("the gzip data are corrupt (zlib: ") +
                                              gzerror(static_cast<gzFile>(mGz), &code) + ")"
                                        : std::string("cannot read (") + std::strerror(errno) + ")";
            throw FormatError(mName + ": " + why + " after " +
                              std::to_string(mSkipped + mConsumed + got) + " bytes" +
                              (mGz ? " of decompressed data" : ""));
        }
        if (n == 0) break;
        got += std::size_t(n);
    }
    return got;
}

std::optional<std::uint64_t> VoxelStream::bytesLeft() const
{
    struct stat st {};
    const off_t at = ftello(mFile);
    if (at < 0 || ::fstat(fileno(mFile), &st) != 0 || st.st_size < at) return std::nullopt;
    return std::uint64_t(st.st_size - at);
}

void VoxelStream::skip(std::uint64_t bytes)
{
    if (mSeekable) {
        // A plain file is sought past them; a seek beyond the end succeeds, so its length is
        // asked first.
        const std::optional<std::uint64_t> left = bytesLeft();
        if (left && *left < bytes)
            throw FormatError(mName + ": the data end within the " + std::to_string(bytes) +
                              " bytes to skip before the voxels (" + std::to_string(*left) +
                              " found)");
        if (fseeko(mFile, off_t(bytes), SEEK_CUR) != 0)
            throw FormatError(mName + ": cannot seek past the " + std::to_string(bytes) +
                              " bytes to skip before the voxels (" + std::strerror(errno) + ")");
        mSkipped += bytes;
        mStart += off_t(bytes);
        return;
    }
    std::vector<std::uint8_t> scratch(std::size_t(std::min<std::uint64_t>(bytes, 1u << 16)));
    for (std::uint64_t left = bytes, round = 0; left > 0; ++round) {
        if (round % 256 == 255) checkInterrupt();  // every 16 MiB
        const std::size_t want = std::size_t(std::min<std::uint64_t>(left, scratch.size()));
        const std::size_t got = readSome(scratch.data(), want);
        left -= got;
        mSkipped += got;
        if (got < want)
            throw FormatError(mName + ": the data end within the " + std::to_string(bytes) +
                              " bytes to skip before the voxels (" + std::to_string(bytes - left) +
                              " found)");
    }
}

void VoxelStream::readAt(std::uint64_t at, void* out, std::size_t bytes)
{
    auto* p = static_cast<std::uint8_t*>(out);
    std::size_t got = 0;
    while (got < bytes) {
        const ssize_t n = ::pread(fileno(mFile), p + got, bytes - got, mStart + off_t(at + got));
        if (n < 0 && errno == EINTR) continue;
        if (n < 0)
            throw FormatError(mName + ": cannot read (" + std::strerror(errno) + ") at byte " +
                              std::to_string(at + got) + " of the voxels");
        if (n == 0) {
            // The file is shorter than the voxels.
            struct stat st {};
            const std::uint64_t found =
                ::fstat(fileno(mFile), &st) == 0 && st.st_size > mStart
                    ? std::min<std::uint64_t>(std::uint64_t(st.st_size - mStart), at + got)
                    : 0;
            throw endOfData(found);
        }
        got += std::size_t(n);
    }
}

void completeAxes(std::array<double, 9>& axes, std::array<bool, 3> usable)
{
    using Vec = std::array<double, 3>;
    auto column = [&](int c) {
        return Vec{axes[std::size_t(c)], axes[std::size_t(3 + c)], axes[std::size_t(6 + c)]};
    };
    auto norm = [](const Vec& v) { return std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]); };
    for (int c = 0; c < 3; ++c) {
        if (usable[std::size_t(c)]) continue;
        const int a = (c + 1) % 3, b = (c + 2) % 3;
        Vec v{};
        double n = 0;
        if (usable[std::size_t(a)] && usable[std::size_t(b)]) {
            const Vec p = column(a), q = column(b);
            v = {p[1] * q[2] - p[2] * q[1], p[2] * q[0] - p[0] * q[2], p[0] * q[1] - p[1] * q[0]};
            n = norm(v);
        }
        // Parallel axes (or fewer than two): the first index axis far from the axes' span.
        for (int k : {c, a, b}) {
            if (n > 1e-6) break;
            v = {0, 0, 0};
            v[std::size_t(k)] = 1;
            for (int u = 0; u < 3; ++u) {
                if (!usable[std::size_t(u)]) continue;
                const Vec w = column(u);
                const double d = v[0] * w[0] + v[1] * w[1] + v[2] * w[2];
                for (int r = 0; r < 3; ++r) v[std::size_t(r)] -= d * w[std::size_t(r)];
            }
            n = norm(v);
            if (n <= 0.5) n = 0;
        }
        for (int r = 0; r < 3; ++r) axes[std::size_t(r * 3 + c)] = v[std::size_t(r)] / n;
        usable[std::size_t(c)] = true;
    }
}

void readRowsAt(VoxelStream& stream, SampleType t, bool swap, const Dims& d, std::size_t z0,
                std::size_t count, std::size_t y0, std::size_t y1, std::vector<std::uint8_t>& buf,
                float* out, ConversionLoss& loss, const Scaling* scaling)
{
    const std::size_t n = d.x * (y1 - y0), size = sampleSize(t);
    buf.resize(n * size);
    for (std::size_t k = 0; k < count; ++k) {
        stream.readAt(((z0 + k) * d.y + y0) * d.x * size, buf.data(), buf.size());
        toFloat(t, swap, buf.data(), n, out + k * n, loss, scaling);
    }
}

void VoxelStream::read(void* out, std::size_t bytes)
{
    const std::size_t got = readSome(static_cast<std::uint8_t*>(out), bytes);
    mConsumed += got;
    if (got < bytes) throw endOfData(mConsumed);
}

void VoxelStream::pass(std::uint64_t bytes)
{
    constexpr std::uint64_t kReadThrough = 1u << 16;  // below this a seek costs more than reading
    if (mSeekable && bytes > kReadThrough) {
        // A seek beyond the end succeeds: the file's length tells where the data end.
        if (const std::optional<std::uint64_t> left = bytesLeft(); left && *left < bytes) {
            mConsumed += *left;
            throw endOfData(mConsumed);
        }
        if (fseeko(mFile, off_t(bytes), SEEK_CUR) != 0)
            throw FormatError(mName + ": cannot seek (" + std::strerror(errno) + ") past " +
                              std::to_string(bytes) + " bytes at byte " +
                              std::to_string(mConsumed) + " of the voxels");
        mConsumed += bytes;
        return;
    }
    std::uint8_t scratch[4096];
    for (std::uint64_t left = bytes, round = 0; left > 0; ++round) {
        if (round % 4096 == 4095) checkInterrupt();  // every 16 MiB
        const std::size_t want = std::size_t(std::min<std::uint64_t>(left, sizeof scratch));
        const std::size_t got = readSome(scratch, want);
        mConsumed += got;
        left -= got;
        if (got < want) throw endOfData(mConsumed);
    }
}

FormatError VoxelStream::endOfData(std::uint64_t found) const
{
    // The slice the data end in, or the next where they end after its last voxel.
    const std::uint64_t at = mLayout.firstByte + found,
                        step = std::max<std::uint64_t>(1, mLayout.sliceBytes);
    const std::uint64_t span = mLayout.sliceSpan ? mLayout.sliceSpan : step;
    const std::uint64_t slice = at / step + (at % step >= span ? 1 : 0);
    return FormatError(mName + ": the data end in slice " + std::to_string(slice) + " (" +
                       std::to_string(found) + " of the " + std::to_string(mLayout.bytes) +
                       " bytes of voxels expected" + (mGz ? " after decompression" : "") +
                       " found)");
}

}  // namespace brickcast::detail
