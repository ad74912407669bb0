// SPDX-License-Identifier: MIT
// Small volume files the source tests write, all of one known pattern of voxels: raw bytes, gzip
// streams, NRRD headers with attached, detached or split data, and NIfTI files.
#pragma once

#include "sources/volume.h"

#include <nifti2_io.h>

#include <cstddef>
#include <string>
#include <vector>

namespace brickcast::testing {

/// A known 3D pattern: value of voxel (i, j, k).
float pattern(std::size_t i, std::size_t j, std::size_t k);

/// The bytes of slices [z0, z1) of the test pattern, as uint8.
std::string patternSlices(Dims d, std::size_t z0, std::size_t z1);

/// The whole of @p file.
std::string fileBytes(const std::string& file);

/// @p bytes as one gzip stream in @p file.
void writeGzip(const std::string& file, const std::string& bytes);

/// A NRRD of @p d uint8 voxels of the pattern, in @p encoding (raw, gzip or ascii), attached or
/// in a detached file (the header's stem + ".raw"), in @p space with @p directions and origin
/// (10,20,30).
void writeNrrd(const std::string& file, Dims d, const std::string& encoding, bool detached,
               const std::string& space = "right-anterior-superior",
               const std::string& directions = "(0.5,0,0) (0,0.5,0) (0,0,2)");

/// An axis of the NRRDs writeNrrdAxes writes: x, y or z (the volume's), c (components), t (time)
/// or n (no meaning: its index does not change the values).
struct NrrdAxis {
    char name;
    std::size_t size;
};

/// Voxel (i, j, k) of component c at time point t in writeNrrdAxes's files (exact in u16).
float nrrdValue(std::size_t i, std::size_t j, std::size_t k, std::size_t c, std::size_t t);

/// A NRRD of u16 samples along @p axes (the first fastest), with @p fields (kinds, space, ...) in
/// its header, raw or gzip, its data attached or split over @p parts detached files (a LIST of
/// pieces of @p subdim axes, when given).
void writeNrrdAxes(const std::string& file, const std::vector<NrrdAxis>& axes,
                   const std::string& fields, const std::string& encoding, std::size_t parts = 0,
                   int subdim = 0);

/// A NIfTI file of @p d voxels; of @p frames time points (dim[4]) and @p components vector
/// components (dim[5]) where above 1, volume v = component * frames + frame holding the pattern
/// from slice 10 v on (int16 data).
void writeNifti(const std::string& file, Dims d, int datatype, int frames = 1, int components = 1,
                int type = NIFTI_FTYPE_NIFTI1_1);

}  // namespace brickcast::testing
