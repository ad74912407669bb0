// SPDX-License-Identifier: MIT
// Planning a conversion before anything is written: each level cut into as few bands of brick
// rows as the memory budget allows, and the working set and the voxel spacing checked against
// what this machine and OpenVDB can hold.
#include "store/convert_steps.h"

#include "core/error.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <unistd.h>

namespace brickcast::convert {

namespace fs = std::filesystem;

namespace {

/// Rows of a level of @p d voxels that a band of @p rows brick rows reads: its own and A more on
/// either side, at most the level's.
double windowRows(const Dims& d, std::size_t rows, const ConvertOptions& opt)
{
    return std::min(double(d.y), double(rows) * opt.brickSize + 2 * opt.apron);
}

/// Bytes a band of @p rows brick rows keeps at a level of @p d voxels: its ring of up to
/// B + 2A + 2 window slices (the rows and A more on either side) in the store's type, and one
/// slab of about 8 MiB (at least one window) as floats, counted once more in the store's type for
/// the slices it becomes.
double bandBytes(const Dims& d, std::size_t rows, ValueType type, const ConvertOptions& opt)
{
    const double e = opt.brickSize + 2 * opt.apron;
    const double window = double(d.x) * windowRows(d, rows, opt);
    const double slab =
        std::max(std::min(double(8 << 20), double(d.z) * window * sizeof(float)), window * 4.0);
    return std::min(e + 2, double(d.z)) * window * double(valueTypeSize(type)) +
           slab * (1 + double(valueTypeSize(type)) / sizeof(float));
}

double physicalMemory()
{
    double physical = double(::sysconf(_SC_PHYS_PAGES)) * double(::sysconf(_SC_PAGESIZE));
    // A container's memory limit (cgroup v2), where one is set, is what the process may use.
    std::ifstream limit("/sys/fs/cgroup/memory.max");
    double cgroup = 0;
    if (limit >> cgroup && cgroup > 0) physical = std::min(physical, cgroup);
    return physical;
}

std::string gib(double bytes)
{
    char text[32];
    std::snprintf(text, sizeof text, "%.1f GiB", bytes / double(1u << 30));
    return text;
}

}  // namespace

std::vector<Plan> planLevels(const std::vector<Dims>& dims, ValueType type,
                             const ConvertOptions& opt, bool readsRows)
{
    // A budget beyond half the machine's memory would only make the working-set check refuse
    // what smaller bands convert.
    const double budget = opt.memoryBudget > 0
                              ? std::min(double(opt.memoryBudget), physicalMemory() / 2)
                              : std::min(double(std::size_t(2) << 30), physicalMemory() / 4);
    std::vector<Plan> plans;
    for (const Dims& d : dims) {
        Plan p;
        p.dims = d;
        const std::uint32_t rows = bricksAlong(d.y, opt.brickSize);
        std::uint32_t lo = 1, hi = rows;  // the most rows within the budget, at least one
        while (lo < hi) {
            const std::uint32_t mid = lo + (hi - lo + 1) / 2;
            if (bandBytes(d, mid, type, opt) <= budget)
                lo = mid;
            else
                hi = mid - 1;
        }
        p.bands = (rows + lo - 1) / lo;
        p.bandRows = (rows + p.bands - 1) / p.bands;
        p.copied = plans.empty() && p.bands > 1 && !readsRows;
        plans.push_back(p);
    }
    return plans;
}

void checkWorkingSet(const std::vector<Plan>& plans, std::size_t bricks, ValueType type,
                     const ConvertOptions& opt, const std::string& what, const std::string& folder)
{
    const double e = opt.brickSize + 2 * opt.apron;
    double band = 0;
    for (const Plan& p : plans) band = std::max(band, bandBytes(p.dims, p.bandRows, type, opt));
    // Copying a source that reads whole slices takes one slab of them (about 8 MiB, at least a
    // slice) as floats and as store values.
    const Dims& d = plans[0].dims;
    if (plans[0].copied)
        band = std::max(band, std::max(double(8 << 20), double(d.x) * double(d.y) * 4.0) *
                                  (1 + double(valueTypeSize(type)) / sizeof(float)));
    // The bricks of the file being filled and of the one being written (no more than there are).
    const std::size_t waiting = 2 * std::min<std::size_t>(std::size_t(opt.bricksPerFile), bricks);
    const double bytes =
        band + double(waiting) * e * e * e * sizeof(float) + double(bricks) * sizeof(BrickRecord);
    const double physical = physicalMemory();
    const std::string size = dimsText(d) + " at brick size " + std::to_string(opt.brickSize);
    if (physical > 0 && bytes > physical) {
        const double rows = windowRows(d, plans[0].bandRows, opt);
        const int slices = int(std::min(e + 2, double(d.z)));
        throw ValueError(what + ": converting " + size + " needs about " + gib(bytes) +
                         " of memory (the converter holds " + std::to_string(slices) +
                         (slices == 1 ? " slice" : " slices") + " of " + std::to_string(d.x) + "x" +
                         std::to_string(std::size_t(rows)) + " voxels, up to " +
                         std::to_string(waiting) + " bricks of " + std::to_string(int(e)) +
                         "^3 values waiting to be written (fewer with fewer bricks per file) "
                         "and one record for each of " +
                         std::to_string(bricks) + " bricks), more than this machine's " +
                         gib(physical));
    }
    auto levelBytes = [&](const Dims& l) {
        return double(l.x) * double(l.y) * double(l.z) * double(valueTypeSize(type));
    };
    double temporary = 0;
    for (std::size_t k = 0; k < plans.size(); ++k) {
        const double held = (k > 0 || plans[0].copied ? levelBytes(plans[k].dims) : 0) +
                            (k + 1 < plans.size() ? levelBytes(plans[k + 1].dims) : 0);
        temporary = std::max(temporary, held);
    }
    std::error_code ec;
    const fs::space_info space = fs::space(folder, ec);
    if (!ec && double(space.available) < temporary)
        throw ValueError(what + ": converting " + size + " needs about " + gib(temporary) +
                         " of temporary files in " + folder + " (the next pyramid level" +
                         (plans[0].copied ? ", and a copy of the source, which reads whole "
                                            "slices in order only"
                                          : "") +
                         "), more than the " + gib(double(space.available)) + " free there");
}

void checkSpacing(const std::array<double, 3>& spacing, std::size_t levels,
                  const ConvertOptions& opt, const std::string& what)
{
    const std::string text =
        numberText(spacing[0]) + " " + numberText(spacing[1]) + " " + numberText(spacing[2]);
    for (double v : spacing)
        if (!(v > 0 && std::isfinite(v)))
            throw ValueError(what + ": voxel spacing " + text + ": expected 3 finite numbers > 0");
    for (std::uint32_t level : {std::uint32_t(0), std::uint32_t(levels - 1)}) {
        try {
            auto t = brickTransform(spacing, level, {0, 0, 0}, opt);
            const openvdb::Vec3d size = t->voxelSize();
            for (int a = 0; a < 3; ++a)
                if (!std::isfinite(size[a])) throw openvdb::ArithmeticError("infinite voxel");
        } catch (const openvdb::Exception& e) {
            throw ValueError(what + ": voxel spacing " + text +
                             " cannot be stored in OpenVDB transforms at level " +
                             std::to_string(level) + " (" + e.what() +
                             "); give the spacing in other units (e.g. mm rather than m)");
        }
    }
}

}  // namespace brickcast::convert
