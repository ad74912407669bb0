// SPDX-License-Identifier: MIT
#include "gl/shader.h"

#include "core/error.h"
#include "testing/gl_fixture.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>

namespace brickcast {
namespace {

namespace fs = std::filesystem;

/// A scratch shader folder, selected through BRICKCAST_SHADER_DIR for the test's lifetime.
class ShaderDir : public ::testing::Test {
protected:
    void SetUp() override
    {
        mDir = fs::temp_directory_path() / ("brickcast_shaders_" + std::to_string(::getpid()));
        fs::create_directories(mDir);
        setenv("BRICKCAST_SHADER_DIR", mDir.c_str(), 1);
    }
    void TearDown() override
    {
        unsetenv("BRICKCAST_SHADER_DIR");
        fs::remove_all(mDir);
    }
    void write(const std::string& name, const std::string& text)
    {
        std::ofstream(mDir / name) << text;
    }
    fs::path mDir;
};

TEST_F(ShaderDir, IncludesAndDefinesAreAssembled)
{
    write("main.comp", "#version 450\n#include \"lib.glsl\"\nvoid main() {}\n");
    write("lib.glsl", "float twice(float x) { return 2.0 * x; }\n");
    gl::ShaderSource s = gl::ShaderSource::load("main.comp", {{"BC_FEATURE", "1"}});
    EXPECT_NE(s.text.find("#version 450\n#define BC_FEATURE 1\n#line 2 0\n"), std::string::npos)
        << s.text;
    EXPECT_NE(s.text.find("#line 1 1\nfloat twice"), std::string::npos) << s.text;
    EXPECT_NE(s.text.find("#line 3 0\nvoid main"), std::string::npos) << s.text;
    EXPECT_EQ(s.files, (std::vector<std::string>{"main.comp", "lib.glsl"}));
}

TEST_F(ShaderDir, MissingIncludesAndRecursionAreErrors)
{
    write("a.comp", "#version 450\n#include \"missing.glsl\"\n");
    EXPECT_THROW(gl::ShaderSource::load("a.comp", {}), IoError);
    write("b.comp", "#version 450\n#include \"c.glsl\"\n");
    write("c.glsl", "#include \"c.glsl\"\n");
    EXPECT_THROW(gl::ShaderSource::load("b.comp", {}), FormatError);
}

TEST_F(ShaderDir, CompileErrorNamesFileAndLine)
{
    BC_REQUIRE_GL();
    write("broken.comp",
          "#version 450\nlayout(local_size_x = 1) in;\n#include \"bad.glsl\"\nvoid main() {}\n");
    write("bad.glsl", "// first line\nfloat f() { return undefined_name; }\n");
    try {
        gl::Program::compute("broken.comp", {});
        FAIL() << "expected a GlError";
    } catch (const GlError& e) {
        std::string msg = e.what();
        EXPECT_NE(msg.find("shaders/bad.glsl:2"), std::string::npos) << msg;
        EXPECT_NE(msg.find("driver log"), std::string::npos) << msg;
    }
}

}  // namespace
}  // namespace brickcast
