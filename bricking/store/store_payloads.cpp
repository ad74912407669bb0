// SPDX-License-Identifier: MIT
// GPU payloads in a store (store/gpu_codec.h): reading a codec's pack and index, the CPU decode
// of a brick through a codec, the brick-wise decoded level of the CPU reference, and writing the
// payloads of a finished store's bricks (convert --gpu-codec).
#include "store/brick_store.h"
#include "core/parallel.h"
#include "store/convert_steps.h"
#include "store/store_layout.h"

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/interrupt.h"
#include "core/progress.h"


#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>

namespace brickcast {

namespace fs = std::filesystem;

BrickStore::PayloadFiles::~PayloadFiles()
{
    if (fd >= 0) ::close(fd);
}

void BrickStore::openPayloads()
{
    for (const PayloadSetInfo& set : mInfo.gpuCodecs) {
        auto files = std::make_unique<PayloadFiles>();
        files->payloads.info = set;
        const std::string indexPath = (fs::path(mPath) / set.index).string();
        std::ifstream in(indexPath, std::ios::binary);
        if (!in) throw IoError(indexPath + ": cannot open the " + set.codec.name() + " payload index");
        std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
        files->payloads.records = gpucodec::decodeIndex(bytes, set.codec, indexPath);
        if (files->payloads.records.size() != mRecords.size())
            throw FormatError(indexPath + ": holds " + std::to_string(files->payloads.records.size()) +
                              " payload records, the store has " + std::to_string(mRecords.size()) + " bricks");
        const std::size_t expect = set.codec.payloadBytes(mInfo.edge());
        mStamps.push_back(stampOf(indexPath));
        files->packPath = (fs::path(mPath) / set.pack).string();
        mStamps.push_back(stampOf(files->packPath));
        files->packStamp = mStamps.size() - 1;
        const std::uint64_t packSize = mStamps.back().size;
        for (std::size_t i = 0; i < mRecords.size(); ++i) {
            const PayloadRecord& p = files->payloads.records[i];
            const bool coded = p.kind == PayloadKind::Coded;
            if ((coded && (p.length != expect || p.offset + p.length > packSize)) || (!coded && p.length != 0) ||
                (p.kind == PayloadKind::Constant) != mRecords[i].constant())
                throw FormatError(indexPath + ": record " + std::to_string(i) + " (" + brickName(mRecords[i]) +
                                  ") does not fit the pack file, the codec's brick size or the brick's kind");
        }
        mPayloads.push_back(std::move(files));
    }
}

bool BrickStore::hasPayloads(const GpuCodec& codec) const
{
    if (codec.raw()) return true;
    for (const auto& p : mPayloads)
        if (p->payloads.info.codec == codec) return true;
    return false;
}

const BrickStore::Payloads& BrickStore::payloads(const GpuCodec& codec) const
{
    return payloadFiles(codec).payloads;
}

BrickStore::PayloadFiles& BrickStore::payloadFiles(const GpuCodec& codec) const
{
    for (const auto& p : mPayloads)
        if (p->payloads.info.codec == codec) return *p;
    std::string have = "raw";
    for (const auto& p : mPayloads) have += ", " + p->payloads.info.codec.name();
    throw ValueError(mPath + ": holds no " + codec.name() + " GPU payloads (it has: " + have +
                     "); convert the source again with --gpu-codec " + codec.name());
}

void BrickStore::readPayload(const GpuCodec& codec, std::size_t record, std::vector<std::uint8_t>& out) const
{
    PayloadFiles* files = &payloadFiles(codec);
    const PayloadRecord& p = files->payloads.records.at(record);
    out.resize(p.length);
    if (p.kind != PayloadKind::Coded) return;
    std::call_once(files->opened, [&] {
        checkStamp(mStamps[files->packStamp]);
        const int f = ::open(files->packPath.c_str(), O_RDONLY | O_CLOEXEC);
        if (f < 0) throw IoError(files->packPath + ": cannot open GPU payloads (" + std::strerror(errno) + ")");
        files->fd = f;
    });
    const std::string what = "brick " + brickName(mRecords[record]) + "'s " + codec.name() + " payload in " + files->packPath;
    std::size_t done = 0;
    while (done < out.size()) {
        const ssize_t got = ::pread(files->fd, out.data() + done, out.size() - done, off_t(p.offset + done));
        if (got < 0 && errno == EINTR) continue;
        if (got < 0) throw IoError(what + ": cannot be read (" + std::strerror(errno) + ")");
        if (got == 0) {
            checkStamp(mStamps[files->packStamp]);
            throw FormatError(what + ": the file ends before it");
        }
        done += std::size_t(got);
    }
    if (store::hashOf(out.data(), out.size()) != p.hash) {
        checkStamp(mStamps[files->packStamp]);
        throw FormatError(what + ": checksum mismatch (the payload is corrupt)");
    }
}

void BrickStore::readDecoded(const GpuCodec& codec, std::size_t record, float* values) const
{
    const BrickRecord& r = mRecords.at(record);
    const PayloadRecord* p = codec.raw() ? nullptr : &payloads(codec).records[record];
    if (!p || p->kind == PayloadKind::Grid || r.constant()) {
        readInto(r, values, nullptr);
        return;
    }
    std::vector<std::uint8_t> bytes;
    readPayload(codec, record, bytes);
    const int e = mInfo.edge();
    gpucodec::decode(codec, *p, bytes.data(), bytes.size(), e, values, "brick " + brickName(r));
}

DecodedLevel::DecodedLevel(const BrickStore& store, int level, const GpuCodec& codec)
{
    const StoreInfo& info = store.info();
    if (level < 0 || std::size_t(level) >= info.levels.size())
        throw ValueError(store.path() + ": no level " + std::to_string(level));
    const LevelInfo& l = info.levels[std::size_t(level)];
    mDims = l.dims;
    mBrick = info.brickSize;
    mApron = info.apron;
    mEdge = info.edge();
    mBricks = l.bricks;
    const std::size_t n = std::size_t(mEdge) * mEdge * mEdge;
    mValues.resize(l.brickCount());
    for (std::size_t i = 0; i < l.brickCount(); ++i) {
        mValues[i].resize(n);
        store.readDecoded(codec, l.firstRecord + i, mValues[i].data());
        // The renderers' rule for non-finite values (render/render_volume.h).
        for (float& v : mValues[i])
            if (!std::isfinite(v)) v = float(std::isnan(v) || v < 0 ? info.valueMin : info.valueMax);
    }
}

double DecodedLevel::sample(const double uIn[3]) const
{
    const long long n[3] = {(long long)mDims.x, (long long)mDims.y, (long long)mDims.z};
    double u[3];
    long long owner[3];
    for (int a = 0; a < 3; ++a) {
        u[a] = std::clamp(uIn[a], 0.0, double(n[a] - 1));
        owner[a] = std::clamp((long long)std::floor(u[a] + 0.5), 0LL, n[a] - 1) / mBrick;
    }
    const std::vector<float>& v =
        mValues[std::size_t(owner[0] + (long long)mBricks[0] * (owner[1] + (long long)mBricks[1] * owner[2]))];
    long long i0[3];
    double w[3];
    for (int a = 0; a < 3; ++a) {
        // Brick-local coordinate: voxel c of the level is brick voxel c - owner * B + A.
        const double local = u[a] - double(owner[a] * mBrick) + mApron;
        const double f = std::floor(local);
        w[a] = local - f;
        i0[a] = std::clamp((long long)f, 0LL, (long long)mEdge - 2);
        w[a] = local - double(i0[a]);
    }
    auto at = [&](long long x, long long y, long long z) {
        return double(v[std::size_t((z * mEdge + y) * mEdge + x)]);
    };
    const long long x = i0[0], y = i0[1], z = i0[2];
    const double c00 = at(x, y, z) * (1 - w[0]) + at(x + 1, y, z) * w[0];
    const double c10 = at(x, y + 1, z) * (1 - w[0]) + at(x + 1, y + 1, z) * w[0];
    const double c01 = at(x, y, z + 1) * (1 - w[0]) + at(x + 1, y, z + 1) * w[0];
    const double c11 = at(x, y + 1, z + 1) * (1 - w[0]) + at(x + 1, y + 1, z + 1) * w[0];
    return (c00 * (1 - w[1]) + c10 * w[1]) * (1 - w[2]) + (c01 * (1 - w[1]) + c11 * w[1]) * w[2];
}

namespace convert {

PayloadSetInfo writePayloads(const BrickStore& store, const std::string& folder, const GpuCodec& codec, bool progress)
{
    PayloadSetInfo set;
    set.codec = codec;
    set.pack = "gpu-" + codec.stem() + ".pack";
    set.index = "gpu-" + codec.stem() + ".index";
    const std::string packPath = folder + "/" + set.pack;
    const int e = store.info().edge();
    const std::size_t n = std::size_t(e) * e * e;
    const std::vector<BrickRecord>& records = store.records();
    std::vector<PayloadRecord> out(records.size());
    errno = 0;
    std::ofstream pack(packPath, std::ios::binary | std::ios::trunc);
    if (!pack) throw IoError(packPath + ": cannot create GPU payloads" + writeFailureReason(errno));
    Progress shown("convert: " + codec.name() + " payloads", "bricks", records.size(), progress);
    // Chunks of bricks encoded in parallel, then appended in order.
    constexpr std::size_t kChunk = 64;
    std::vector<std::vector<std::uint8_t>> bytes(kChunk);
    for (std::size_t first = 0; first < records.size(); first += kChunk) {
        checkInterrupt();
        const std::size_t count = std::min(kChunk, records.size() - first);
        parallelFor(0, count, [&](std::size_t k) {
            const std::size_t i = first + k;
            const BrickRecord& r = records[i];
            bytes[k].clear();
            if (r.constant()) {
                out[i].kind = PayloadKind::Constant;
                return;
            }
            if (r.flags & BrickRecord::kNonFinite) {
                out[i].kind = PayloadKind::Grid;
                return;
            }
            std::vector<float> values(n);
            store.readInto(r, values.data(), nullptr);
            out[i] = gpucodec::encode(codec, values.data(), e, bytes[k]);
        });
        for (std::size_t k = 0; k < count; ++k) {
            PayloadRecord& p = out[first + k];
            switch (p.kind) {
            case PayloadKind::Constant: ++set.constant; break;
            case PayloadKind::Grid: ++set.grid; break;
            case PayloadKind::Coded:
                ++set.coded;
                set.maxError = std::max(set.maxError, p.maxError);
                p.offset = set.packBytes;
                pack.write(reinterpret_cast<const char*>(bytes[k].data()), std::streamsize(bytes[k].size()));
                set.packBytes += bytes[k].size();
                break;
            }
        }
        shown.update(first + count);
    }
    pack.close();
    if (!pack) throw IoError(packPath + ": cannot write GPU payloads" + writeFailureReason(errno));
    syncToDisk(packPath);
    const std::vector<std::uint8_t> index = gpucodec::encodeIndex(codec, out);
    const std::string indexPath = folder + "/" + set.index;
    writeBytes(indexPath, std::string(index.begin(), index.end()), indexPath + ": cannot write");
    syncToDisk(indexPath);
    shown.finish();
    return set;
}

}  // namespace convert

}  // namespace brickcast
