// SPDX-License-Identifier: MIT
// Checked reading of JSON documents (nlohmann::json underneath). Every access knows its JSON path,
// so errors read "scene.json: /camera/fov_y: expected a number in (0, 180), got 270". An object
// reader records the keys it consumed; finish() rejects any key nobody asked for.
#pragma once

#include <nlohmann/json.hpp>

#include <array>
#include <optional>
#include <set>
#include <string>
#include <vector>

namespace brickcast {

class JsonObject {
public:
    /// @throw FormatError when @p value is not an object.
    JsonObject(const nlohmann::json& value, std::string file, std::string path);

    bool has(const std::string& key) const;
    const std::string& path() const { return mPath; }
    const std::string& file() const { return mFile; }
    std::string keyPath(const std::string& key) const;

    double number(const std::string& key) const;
    double number(const std::string& key, double fallback) const;
    /// An integer in [lo, hi]. @throw FormatError otherwise.
    long long integer(const std::string& key, long long lo, long long hi) const;
    long long integer(const std::string& key, long long lo, long long hi, long long fallback) const;
    bool boolean(const std::string& key, bool fallback) const;
    std::string string(const std::string& key) const;
    std::string string(const std::string& key, const std::string& fallback) const;
    /// One of @p choices; the error lists them.
    std::string choice(const std::string& key, const std::vector<std::string>& choices) const;
    std::string choice(const std::string& key, const std::vector<std::string>& choices,
                       const std::string& fallback) const;
    template <std::size_t N>
    std::array<double, N> vector(const std::string& key) const;
    template <std::size_t N>
    std::array<double, N> vector(const std::string& key,
                                 const std::array<double, N>& fallback) const;
    JsonObject object(const std::string& key) const;
    std::vector<JsonObject> objectArray(const std::string& key) const;
    std::vector<std::string> stringArray(const std::string& key) const;
    const nlohmann::json& raw(const std::string& key) const;

    /// @throw FormatError naming the first key that was never read, with the keys that are allowed.
    void finish(const std::vector<std::string>& allowed) const;

    /// A FormatError for @p key, "file: /path/key: message".
    [[noreturn]] void fail(const std::string& key, const std::string& message) const;

private:
    const nlohmann::json& at(const std::string& key) const;

    const nlohmann::json* mValue;
    std::string mFile;
    std::string mPath;
    mutable std::set<std::string> mUsed;
};

/// Parses @p text as JSON. @throw FormatError with the file name, line and column of a syntax
/// error.
nlohmann::json parseJson(const std::string& text, const std::string& file);

/// Reads and parses a JSON file. @throw IoError if unreadable, FormatError if malformed.
nlohmann::json readJsonFile(const std::string& path);

template <std::size_t N>
std::array<double, N> JsonObject::vector(const std::string& key) const
{
    const nlohmann::json& v = at(key);
    if (!v.is_array() || v.size() != N)
        fail(key, "expected an array of " + std::to_string(N) + " numbers, got " + v.dump());
    std::array<double, N> out{};
    for (std::size_t i = 0; i < N; ++i) {
        if (!v[i].is_number())
            fail(key, "expected an array of " + std::to_string(N) + " numbers, got " + v.dump());
        out[i] = v[i].get<double>();
    }
    return out;
}

template <std::size_t N>
std::array<double, N> JsonObject::vector(const std::string& key,
                                         const std::array<double, N>& fallback) const
{
    return has(key) ? vector<N>(key) : fallback;
}

}  // namespace brickcast
