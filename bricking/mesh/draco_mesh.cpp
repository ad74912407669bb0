// SPDX-License-Identifier: MIT
#include "mesh/draco_mesh.h"

#include "core/error.h"

#include <algorithm>
#include <cmath>

#include <draco/compression/decode.h>
#include <draco/compression/encode.h>
#include <draco/io/mesh_io.h>
#include <draco/mesh/mesh.h>

namespace brickcast::mesh {

namespace {

template <typename T>
int addAttribute(draco::Mesh& mesh, draco::GeometryAttribute::Type type, draco::DataType dataType,
                 const std::vector<T>& values)
{
    const std::size_t points = values.size() / 3;
    draco::GeometryAttribute ga;
    ga.Init(type, nullptr, 3, dataType, false, sizeof(T) * 3, 0);
    const int id = mesh.AddAttribute(ga, true, std::uint32_t(points));
    draco::PointAttribute* att = mesh.attribute(id);
    for (std::size_t i = 0; i < points; ++i)
        att->SetAttributeValue(draco::AttributeValueIndex(std::uint32_t(i)), &values[3 * i]);
    return id;
}

template <typename T>
std::string encode(const std::vector<T>& positions, draco::DataType dataType,
                   const std::vector<float>& normals, const std::vector<std::uint32_t>& triangles,
                   const DracoOptions& options, bool quantisePositions, int* positionId, int* normalId)
{
    draco::Mesh mesh;
    mesh.set_num_points(std::uint32_t(positions.size() / 3));
    const int pos = addAttribute(mesh, draco::GeometryAttribute::POSITION, dataType, positions);
    int nrm = -1;
    if (!normals.empty() && quantisePositions) {
        nrm = addAttribute(mesh, draco::GeometryAttribute::NORMAL, draco::DT_FLOAT32, normals);
    } else if (!normals.empty()) {
        // Integer meshes (neuroglancer's fragments): normals as integers too, coded losslessly
        // like the positions; neuroglancer's decoder cannot read Draco's quantised normals.
        std::vector<std::int16_t> q(normals.size());
        for (std::size_t i = 0; i < q.size(); ++i)
            q[i] = std::int16_t(std::lround(std::clamp(normals[i], -1.0f, 1.0f) * kNormalScale));
        addAttribute(mesh, draco::GeometryAttribute::GENERIC, draco::DT_INT16, q);
    }
    mesh.SetNumFaces(triangles.size() / 3);
    for (std::size_t f = 0; f < triangles.size() / 3; ++f) {
        draco::Mesh::Face face;
        for (int k = 0; k < 3; ++k) face[k] = draco::PointIndex(triangles[3 * f + std::size_t(k)]);
        mesh.SetFace(draco::FaceIndex(std::uint32_t(f)), face);
    }
    draco::Encoder enc;
    const int speed = 10 - options.compressionLevel;
    enc.SetSpeedOptions(speed, speed);
    enc.SetEncodingMethod(draco::MESH_EDGEBREAKER_ENCODING);
    if (quantisePositions)
        enc.SetAttributeQuantization(draco::GeometryAttribute::POSITION, options.positionBits);
    if (nrm >= 0) enc.SetAttributeQuantization(draco::GeometryAttribute::NORMAL, kNormalBits);
    draco::EncoderBuffer buf;
    const draco::Status st = enc.EncodeMeshToBuffer(mesh, &buf);
    if (!st.ok()) throw InvariantError(std::string("Draco could not encode a mesh: ") + st.error_msg());
    if (positionId) *positionId = int(mesh.attribute(pos)->unique_id());
    if (normalId) *normalId = nrm >= 0 ? int(mesh.attribute(nrm)->unique_id()) : -1;
    return std::string(buf.data(), buf.size());
}

/// @p mesh as a DracoMesh; @throw FormatError "@p what: ..." without 3-component positions.
DracoMesh fromDraco(const draco::Mesh& mesh, const std::string& what);

}  // namespace

std::string encodeIntegerMesh(const std::vector<std::int32_t>& positions,
                              const std::vector<float>& normals,
                              const std::vector<std::uint32_t>& triangles, const DracoOptions& options)
{
    return encode(positions, draco::DT_INT32, normals, triangles, options, false, nullptr, nullptr);
}

std::string encodeFloatMesh(const std::vector<float>& positions, const std::vector<float>& normals,
                            const std::vector<std::uint32_t>& triangles, const DracoOptions& options,
                            int* positionId, int* normalId)
{
    return encode(positions, draco::DT_FLOAT32, normals, triangles, options, true, positionId,
                  normalId);
}

DracoMesh decodeMesh(const std::uint8_t* data, std::size_t size, const std::string& what)
{
    draco::DecoderBuffer buf;
    buf.Init(reinterpret_cast<const char*>(data), size);
    draco::Decoder dec;
    auto decoded = dec.DecodeMeshFromBuffer(&buf);
    if (!decoded.ok())
        throw FormatError(what + ": not a Draco mesh (" + decoded.status().error_msg_string() + ")");
    return fromDraco(*decoded.value(), what);
}

DracoMesh readMeshFile(const std::string& path)
{
    auto read = draco::ReadMeshFromFile(path);
    if (!read.ok())
        throw FormatError(path + ": cannot read it as a mesh (" + read.status().error_msg_string() +
                          "; .drc, .ply, .obj and .stl are read)");
    return fromDraco(*read.value(), path);
}

namespace {

DracoMesh fromDraco(const draco::Mesh& mesh, const std::string& what)
{
    const draco::PointAttribute* pos = mesh.GetNamedAttribute(draco::GeometryAttribute::POSITION);
    if (!pos || pos->num_components() != 3)
        throw FormatError(what + ": the Draco mesh has no 3-component position attribute");
    DracoMesh out;
    out.integerPositions = pos->data_type() == draco::DT_INT32;
    out.positionValues = pos->size();
    const std::uint32_t points = mesh.num_points();
    out.positions.resize(std::size_t(points) * 3);
    for (std::uint32_t p = 0; p < points; ++p)
        pos->ConvertValue<double, 3>(pos->mapped_index(draco::PointIndex(p)), &out.positions[3 * std::size_t(p)]);
    if (const draco::PointAttribute* nrm = mesh.GetNamedAttribute(draco::GeometryAttribute::NORMAL)) {
        out.normals.resize(std::size_t(points) * 3);
        for (std::uint32_t p = 0; p < points; ++p)
            nrm->ConvertValue<float, 3>(nrm->mapped_index(draco::PointIndex(p)), &out.normals[3 * std::size_t(p)]);
    } else if (const draco::PointAttribute* g = mesh.GetNamedAttribute(draco::GeometryAttribute::GENERIC);
               g && g->num_components() == 3 && g->data_type() == draco::DT_INT16) {
        out.normals.resize(std::size_t(points) * 3);
        for (std::uint32_t p = 0; p < points; ++p) {
            std::int16_t v[3];
            g->GetValue(g->mapped_index(draco::PointIndex(p)), v);
            for (int k = 0; k < 3; ++k) out.normals[3 * std::size_t(p) + std::size_t(k)] = float(v[k]) / kNormalScale;
        }
    }
    out.triangles.reserve(std::size_t(mesh.num_faces()) * 3);
    for (std::uint32_t f = 0; f < mesh.num_faces(); ++f) {
        const draco::Mesh::Face& face = mesh.face(draco::FaceIndex(f));
        for (int k = 0; k < 3; ++k) {
            if (face[k].value() >= points)
                throw FormatError(what + ": a Draco triangle names point " +
                                  std::to_string(face[k].value()) + " of " + std::to_string(points));
            out.triangles.push_back(face[k].value());
        }
    }
    return out;
}

}  // namespace

}  // namespace brickcast::mesh
