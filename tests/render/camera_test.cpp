// SPDX-License-Identifier: MIT
#include "render/camera.h"

#include "core/error.h"

#include <gtest/gtest.h>

namespace brickcast {
namespace {

TEST(Camera, CentreRayLooksAtTheTarget)
{
    Camera c;
    c.position = {0, 0, 3};
    c.lookAt = {0, 0, 0};
    c.fovY = 90;
    CameraFrame f = CameraFrame::make(c, 100, 50);
    Ray r = f.ray(50, 25);
    EXPECT_NEAR(r.dir.z, -1.0, 1e-15);
    // The top edge at the centre column is 45 degrees up; the left edge 2x as far out (aspect 2).
    Ray top = f.ray(50, 0);
    EXPECT_NEAR(top.dir.y, -top.dir.z, 1e-12);
    Ray left = f.ray(0, 25);
    EXPECT_NEAR(left.dir.x / left.dir.z, 2.0, 1e-12);
}

TEST(Camera, OrthographicRaysAreParallelAndSpanTheHeight)
{
    Camera c;
    c.projection = Projection::Orthographic;
    c.position = {0, 0, 2};
    c.lookAt = {0, 0, 0};
    c.orthoHeight = 2;
    CameraFrame f = CameraFrame::make(c, 2, 2);
    Ray r = f.ray(0.5, 0.5);
    EXPECT_EQ(r.dir, glm::dvec3(0, 0, -1));
    EXPECT_EQ(r.origin, glm::dvec3(-0.5, 0.5, 2));
}

TEST(Camera, DegenerateCamerasAreRejected)
{
    Camera c;
    c.lookAt = c.position;
    EXPECT_THROW(c.validate(), ValueError);
    Camera d;
    d.position = {0, 2, 0};
    d.lookAt = {0, 0, 0};
    d.up = {0, 1, 0};
    EXPECT_THROW(d.validate(), ValueError);
    Camera e;
    e.fovY = 180;
    EXPECT_THROW(e.validate(), ValueError);
    EXPECT_THROW(CameraFrame::make(Camera{}, 0, 10), ValueError);
}

}  // namespace
}  // namespace brickcast
