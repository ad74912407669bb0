// SPDX-License-Identifier: MIT
#include "testing/source_checks.h"

#include "testing/source_files.h"

#include "core/error.h"

#include <gtest/gtest.h>

namespace brickcast::testing {

void expectPattern(SliceSource& s, Dims d)
{
    ASSERT_EQ(s.dims(), d);
    Volume v = readWholeSource(s);
    for (std::size_t k = 0; k < d.z; ++k)
        for (std::size_t j = 0; j < d.y; ++j)
            for (std::size_t i = 0; i < d.x; ++i)
                ASSERT_EQ(v.value(i, j, k), pattern(i, j, k)) << i << "," << j << "," << k;
}

std::string errorOf(const std::function<void()>& f)
{
    try {
        f();
    } catch (const Error& e) {
        return e.what();
    }
    return "(no error)";
}

void expectError(const std::function<void()>& f, const std::string& text)
{
    const std::string e = errorOf(f);
    EXPECT_NE(e.find(text), std::string::npos) << e;
}

void expectOneWarning(const SliceSource& source, const std::string& text)
{
    const std::vector<SourceWarning> w = source.warnings();
    ASSERT_EQ(w.size(), 1u) << source.description();
    EXPECT_NE(w[0].text.find(text), std::string::npos) << w[0].text;
}

void expectPatternRows(SliceSource& s, std::size_t z0, std::size_t n, std::size_t y0,
                       std::size_t y1)
{
    ASSERT_TRUE(s.readsRows()) << s.description();
    const Dims d = s.dims();
    std::vector<float> rows(d.x * (y1 - y0) * n);
    s.readRows(z0, n, y0, y1, rows.data());
    for (std::size_t k = 0; k < n; ++k)
        for (std::size_t j = y0; j < y1; ++j)
            for (std::size_t i = 0; i < d.x; ++i)
                ASSERT_EQ(rows[(k * (y1 - y0) + (j - y0)) * d.x + i], pattern(i, j, z0 + k))
                    << s.description() << " " << i << "," << j << "," << z0 + k;
}

void expectPages(SliceSource& s, Dims d, const std::vector<std::size_t>& pages)
{
    ASSERT_EQ(s.dims(), d) << s.description();
    ASSERT_EQ(pages.size(), d.z);
    Volume v = readWholeSource(s);
    for (std::size_t k = 0; k < d.z; ++k)
        for (std::size_t j = 0; j < d.y; ++j)
            for (std::size_t i = 0; i < d.x; ++i)
                ASSERT_EQ(v.value(i, j, k), pattern(i, j, pages[k]))
                    << s.description() << " " << i << "," << j << "," << k;
    if (!s.readsRows() || d.y < 3) return;
    std::vector<float> rows(d.x * 2 * (d.z - 1));
    s.readRows(1, d.z - 1, 1, 3, rows.data());
    for (std::size_t k = 1; k < d.z; ++k)
        for (std::size_t j = 1; j < 3; ++j)
            for (std::size_t i = 0; i < d.x; ++i)
                ASSERT_EQ(rows[((k - 1) * 2 + (j - 1)) * d.x + i], pattern(i, j, pages[k]))
                    << s.description() << " rows " << i << "," << j << "," << k;
}

void expectTiffRefused(const std::string& file, const VolumeChoice& planes, const std::string& text)
{
    expectError([&] { openTiffSource(file, planes); }, text);
}

}  // namespace brickcast::testing
