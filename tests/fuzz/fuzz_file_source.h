// SPDX-License-Identifier: MIT
// Shared by the file-format fuzzers: write the input to a file with the format's extension, open
// it with the reader, and read the first slab when the volume is small.
#pragma once

#include "sources/slice_source.h"
#include "core/error.h"

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

template <typename Open>
int fuzzFileSource(const std::uint8_t* data, std::size_t size, const char* extension, Open open)
{
    std::string path = "/tmp/brickcast_fuzz_" + std::to_string(getpid()) + extension;
    if (std::FILE* f = std::fopen(path.c_str(), "wb")) {
        std::fwrite(data, 1, size, f);
        std::fclose(f);
    }
    try {
        auto src = open(path);
        brickcast::Dims d = src->dims();
        if (d.x * d.y <= (1u << 20)) {
            std::vector<float> slab(d.x * d.y);
            src->readSlab(0, 1, slab.data());
        }
    } catch (const brickcast::Error&) {
    }
    std::remove(path.c_str());
    return 0;
}

/// For files of several volumes: @p open(path, choice) with no choice (a file of several is
/// refused without one), then with the component (--channel) and time point (--frame) the
/// input's last byte @p last picks, 0 to 15 each.
template <typename Open>
auto openPicking(const std::string& path, std::uint8_t last, Open open)
{
    try {
        return open(path, brickcast::VolumeChoice{});
    } catch (const brickcast::Error&) {
    }
    return open(path, brickcast::VolumeChoice{{}, last & 15u, (last >> 4) & 15u});
}
