// SPDX-License-Identifier: MIT
#include "core/json_reader.h"

#include "core/atomic_file.h"

#include "core/error.h"

#include <cmath>
#include <fstream>
#include <sstream>

namespace brickcast {

namespace {
std::string joinChoices(const std::vector<std::string>& choices)
{
    std::string s;
    for (std::size_t i = 0; i < choices.size(); ++i) s += (i ? ", " : "") + choices[i];
    return s;
}
}  // namespace

JsonObject::JsonObject(const nlohmann::json& value, std::string file, std::string path)
    : mValue(&value), mFile(std::move(file)), mPath(std::move(path))
{
    if (!value.is_object())
        throw FormatError(mFile + ": " + (mPath.empty() ? "/" : mPath) +
                          ": expected an object, got " + value.dump());
}

bool JsonObject::has(const std::string& key) const
{
    return mValue->contains(key);
}

std::string JsonObject::keyPath(const std::string& key) const
{
    if (key.empty()) return mPath.empty() ? "/" : mPath;
    return mPath + "/" + key;
}

void JsonObject::fail(const std::string& key, const std::string& message) const
{
    throw FormatError(mFile + ": " + keyPath(key) + ": " + message);
}

const nlohmann::json& JsonObject::at(const std::string& key) const
{
    auto it = mValue->find(key);
    if (it == mValue->end()) fail(key, "required key is missing");
    mUsed.insert(key);
    return *it;
}

const nlohmann::json& JsonObject::raw(const std::string& key) const
{
    return at(key);
}

double JsonObject::number(const std::string& key) const
{
    const nlohmann::json& v = at(key);
    if (!v.is_number()) fail(key, "expected a number, got " + v.dump());
    double d = v.get<double>();
    if (!std::isfinite(d)) fail(key, "expected a finite number, got " + v.dump());
    return d;
}

double JsonObject::number(const std::string& key, double fallback) const
{
    return has(key) ? number(key) : fallback;
}

long long JsonObject::integer(const std::string& key, long long lo, long long hi) const
{
    const nlohmann::json& v = at(key);
    if (!v.is_number_integer())
        fail(key, "expected an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) +
                      "], got " + v.dump());
    long long i = v.get<long long>();
    if (v.is_number_unsigned() && v.get<unsigned long long>() > static_cast<unsigned long long>(hi))
        i = hi + 1;
    if (i < lo || i > hi)
        fail(key, "expected an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) +
                      "], got " + v.dump());
    return i;
}

long long JsonObject::integer(const std::string& key, long long lo, long long hi,
                              long long fallback) const
{
    return has(key) ? integer(key, lo, hi) : fallback;
}

bool JsonObject::boolean(const std::string& key, bool fallback) const
{
    if (!has(key)) return fallback;
    const nlohmann::json& v = at(key);
    if (!v.is_boolean()) fail(key, "expected true or false, got " + v.dump());
    return v.get<bool>();
}

std::string JsonObject::string(const std::string& key) const
{
    const nlohmann::json& v = at(key);
    if (!v.is_string()) fail(key, "expected a string, got " + v.dump());
    return v.get<std::string>();
}

std::string JsonObject::string(const std::string& key, const std::string& fallback) const
{
    return has(key) ? string(key) : fallback;
}

std::string JsonObject::choice(const std::string& key,
                               const std::vector<std::string>& choices) const
{
    const nlohmann::json& v = at(key);
    if (v.is_string()) {
        std::string s = v.get<std::string>();
        for (const auto& c : choices)
            if (c == s) return s;
    }
    fail(key, "expected one of " + joinChoices(choices) + ", got " + v.dump());
}

std::string JsonObject::choice(const std::string& key, const std::vector<std::string>& choices,
                               const std::string& fallback) const
{
    return has(key) ? choice(key, choices) : fallback;
}

JsonObject JsonObject::object(const std::string& key) const
{
    const nlohmann::json& v = at(key);
    if (!v.is_object()) fail(key, "expected an object, got " + v.dump());
    return JsonObject(v, mFile, keyPath(key));
}

std::vector<JsonObject> JsonObject::objectArray(const std::string& key) const
{
    const nlohmann::json& v = at(key);
    if (!v.is_array()) fail(key, "expected an array of objects, got " + v.dump());
    std::vector<JsonObject> out;
    for (std::size_t i = 0; i < v.size(); ++i) {
        if (!v[i].is_object())
            fail(key + "/" + std::to_string(i), "expected an object, got " + v[i].dump());
        out.emplace_back(v[i], mFile, keyPath(key) + "/" + std::to_string(i));
    }
    return out;
}

std::vector<std::string> JsonObject::stringArray(const std::string& key) const
{
    const nlohmann::json& v = at(key);
    if (!v.is_array()) fail(key, "expected an array of strings, got " + v.dump());
    std::vector<std::string> out;
    for (std::size_t i = 0; i < v.size(); ++i) {
        if (!v[i].is_string())
            fail(key + "/" + std::to_string(i), "expected a string, got " + v[i].dump());
        out.push_back(v[i].get<std::string>());
    }
    return out;
}

void JsonObject::finish(const std::vector<std::string>& allowed) const
{
    for (auto it = mValue->begin(); it != mValue->end(); ++it) {
        bool known = false;
        for (const auto& a : allowed) known = known || a == it.key();
        if (!known) fail(it.key(), "unknown key (expected one of: " + joinChoices(allowed) + ")");
        if (!mUsed.count(it.key())) fail(it.key(), "key is not used in this context");
    }
}

nlohmann::json parseJson(const std::string& text, const std::string& file)
{
    try {
        return nlohmann::json::parse(text);
    } catch (const nlohmann::json::parse_error& e) {
        // e.byte is the offset of the error; report it as line:column.
        std::size_t line = 1, col = 1;
        for (std::size_t i = 0; i + 1 < e.byte && i < text.size(); ++i) {
            if (text[i] == '\n') {
                ++line;
                col = 1;
            } else {
                ++col;
            }
        }
        std::string what = e.what();
        auto pos = what.find("syntax error");
        throw FormatError(file + ":" + std::to_string(line) + ":" + std::to_string(col) +
                          ": invalid JSON (" +
                          (pos == std::string::npos ? what : what.substr(pos)) + ")");
    } catch (const nlohmann::json::exception& e) {
        // e.g. a number beyond double range (found by fuzzing the manifest parser)
        throw FormatError(file + ": invalid JSON (" + std::string(e.what()) + ")");
    }
}

nlohmann::json readJsonFile(const std::string& path)
{
    return parseJson(readBytes(path), path);
}

}  // namespace brickcast
