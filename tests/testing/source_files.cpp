// SPDX-License-Identifier: MIT
#include "testing/source_files.h"

#include <gtest/gtest.h>

#include <zlib.h>

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>

namespace brickcast::testing {

namespace fs = std::filesystem;

float pattern(std::size_t i, std::size_t j, std::size_t k)
{
    return float((i * 3 + j * 5 + k * 7) % 200);
}

std::string patternSlices(Dims d, std::size_t z0, std::size_t z1)
{
    std::string bytes;
    for (std::size_t k = z0; k < z1; ++k)
        for (std::size_t j = 0; j < d.y; ++j)
            for (std::size_t i = 0; i < d.x; ++i) bytes.push_back(char(pattern(i, j, k)));
    return bytes;
}

std::string fileBytes(const std::string& file)
{
    std::ifstream in(file, std::ios::binary);
    return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

void writeGzip(const std::string& file, const std::string& bytes)
{
    gzFile gz = gzopen(file.c_str(), "wb");
    gzwrite(gz, bytes.data(), unsigned(bytes.size()));
    gzclose(gz);
}

void writeNrrd(const std::string& file, Dims d, const std::string& encoding, bool detached,
               const std::string& space, const std::string& directions)
{
    std::vector<std::uint8_t> data;
    for (std::size_t k = 0; k < d.z; ++k)
        for (std::size_t j = 0; j < d.y; ++j)
            for (std::size_t i = 0; i < d.x; ++i) data.push_back(std::uint8_t(pattern(i, j, k)));
    std::ofstream h(file, std::ios::binary);
    h << "NRRD0004\ntype: uint8\ndimension: 3\nsizes: " << d.x << " " << d.y << " " << d.z << "\n"
      << "space: " << space << "\nspace directions: " << directions
      << "\nspace origin: (10,20,30)\n"
      << "encoding: " << encoding << "\n";
    if (detached) h << "data file: " << fs::path(file).stem().string() << ".raw\n";
    h << "\n";
    std::string dataFile =
        detached
            ? (fs::path(file).parent_path() / (fs::path(file).stem().string() + ".raw")).string()
            : "";
    if (encoding == "raw") {
        if (detached)
            std::ofstream(dataFile, std::ios::binary)
                .write(reinterpret_cast<char*>(data.data()), std::streamsize(data.size()));
        else
            h.write(reinterpret_cast<char*>(data.data()), std::streamsize(data.size()));
    } else if (encoding == "gzip") {
        h.close();
        gzFile gz = gzopen(file.c_str(), "ab");
        gzwrite(gz, data.data(), unsigned(data.size()));
        gzclose(gz);
    } else {
        for (auto v : data) h << int(v) << "\n";
    }
}

float nrrdValue(std::size_t i, std::size_t j, std::size_t k, std::size_t c, std::size_t t)
{
    return pattern(i, j, k) + float(200 * (c % 16) + 4000 * t);
}

void writeNrrdAxes(const std::string& file, const std::vector<NrrdAxis>& axes,
                   const std::string& fields, const std::string& encoding, std::size_t parts,
                   int subdim)
{
    std::vector<std::uint16_t> data;
    std::vector<std::size_t> at(axes.size(), 0);
    for (bool more = true; more;) {
        std::size_t v[5] = {};  // x, y, z, c, t
        for (std::size_t a = 0; a < axes.size(); ++a)
            if (const char* p = std::strchr("xyzct", axes[a].name)) v[p - "xyzct"] = at[a];
        data.push_back(std::uint16_t(nrrdValue(v[0], v[1], v[2], v[3], v[4])));
        more = false;
        for (std::size_t a = 0; a < axes.size() && !more; ++a) {
            more = ++at[a] < axes[a].size;
            if (!more) at[a] = 0;
        }
    }
    std::string bytes(reinterpret_cast<const char*>(data.data()), data.size() * 2);
    auto encoded = [&](const std::string& raw) {
        if (encoding == "raw") return raw;
        std::vector<char> out(compressBound(uLong(raw.size())) + 64);
        z_stream z{};
        deflateInit2(&z, 6, Z_DEFLATED, 16 + 15, 8, Z_DEFAULT_STRATEGY);  // a gzip stream
        z.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(raw.data()));
        z.avail_in = uInt(raw.size());
        z.next_out = reinterpret_cast<Bytef*>(out.data());
        z.avail_out = uInt(out.size());
        deflate(&z, Z_FINISH);
        deflateEnd(&z);
        return std::string(out.data(), z.total_out);
    };
    std::ofstream h(file, std::ios::binary);
    h << "NRRD0004\ntype: ushort\ndimension: " << axes.size() << "\nsizes:";
    for (const NrrdAxis& a : axes) h << " " << a.size;
    h << "\n" << fields << "endian: little\nencoding: " << encoding << "\n";
    if (parts == 0) {
        h << "\n" << encoded(bytes);
        return;
    }
    h << "data file: LIST" << (subdim ? " " + std::to_string(subdim) : "") << "\n";
    const std::string stem = fs::path(file).stem().string();
    for (std::size_t i = 0; i < parts; ++i) {
        const std::string name = stem + "." + std::to_string(i) + ".raw";
        h << name << "\n";
        const std::size_t n = bytes.size() / parts;
        std::ofstream(fs::path(file).parent_path() / name, std::ios::binary)
            << encoded(bytes.substr(i * n, n));
    }
}

void writeNifti(const std::string& file, Dims d, int datatype, int frames, int components, int type)
{
    int64_t dims[8] = {components > 1 ? 5
                       : frames > 1   ? 4
                                      : 3,
                       int64_t(d.x),
                       int64_t(d.y),
                       int64_t(d.z),
                       frames,
                       components,
                       1,
                       1};
    nifti_image* nim = nifti_make_new_nim(dims, datatype, 1);
    ASSERT_NE(nim, nullptr);
    nim->dx = nim->pixdim[1] = 0.8;
    nim->dy = nim->pixdim[2] = 0.9;
    nim->dz = nim->pixdim[3] = 1.5;
    if (datatype == DT_INT16) {
        auto* p = static_cast<std::int16_t*>(nim->data);
        for (std::size_t v = 0; v < std::size_t(frames * components); ++v)
            for (std::size_t k = 0; k < d.z; ++k)
                for (std::size_t j = 0; j < d.y; ++j)
                    for (std::size_t i = 0; i < d.x; ++i)
                        *p++ = std::int16_t(pattern(i, j, k + 10 * v));
    }
    nim->nifti_type = type;
    ASSERT_EQ(nifti_set_filenames(nim, file.c_str(), 0, 1), 0);
    nifti_image_write(nim);
    nifti_image_free(nim);
}

}  // namespace brickcast::testing
