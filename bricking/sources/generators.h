// SPDX-License-Identifier: MIT
// Deterministic synthetic volumes (see docs/scenes.md for the formulas). Each generator is a
// function of the voxel centre, so any slab of any size can be produced independently: conversion
// can stream them and out-of-core tests can make volumes as large as they need.
#pragma once

#include "sources/volume.h"

#include <memory>
#include <string>
#include <vector>

namespace brickcast {

class Generator {
public:
    virtual ~Generator() = default;
    virtual const char* name() const = 0;
    /// The size used when none is given.
    virtual Dims defaultDims() const = 0;
    /// The value at the centre of voxel (i,j,k) of a volume of @p dims.
    virtual double value(const Dims& dims, std::size_t i, std::size_t j, std::size_t k) const = 0;
    /// Value type and range the generator's values fit: [0,1] for most, world-unit distances for
    /// sdf.
    virtual ValueType naturalType() const { return ValueType::F32; }
};

/// The generator names: marschner-lobb, ct-solid, sdf, mixing-layer, ramp.
std::vector<std::string> generatorNames();

/// @throw ValueError for an unknown name, listing the valid ones.
std::unique_ptr<Generator> makeGenerator(const std::string& name);

/// Generates a whole volume of @p dims (both cores). For u8/u16, values in [0,1] are scaled to the
/// type's full range (×255, ×65535) and rounded; f32 stores them as they are.
Volume generateVolume(const std::string& name, Dims dims, ValueType type,
                      std::array<double, 3> spacing = {1, 1, 1});

}  // namespace brickcast
