// SPDX-License-Identifier: MIT
// The project's small exception hierarchy. Messages name the file, field or value at fault and what
// was expected; tools catch brickcast::Error in main, print one line and exit non-zero.
#pragma once

#include <cstdio>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>

namespace brickcast {

/// Base of every error the project reports to a user.
class Error : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

/// A file could not be opened, read, written or renamed.
class IoError : public Error {
public:
    using Error::Error;
};

/// A file or document has the wrong structure, type or value (scene files, raw volumes, images).
class FormatError : public Error {
public:
    using Error::Error;
};

/// A value given by the user is out of range or inconsistent (CLI flags, parameters).
class ValueError : public Error {
public:
    using Error::Error;
};

/// A bad value of one option field (a member of an options struct, by its documented name such as
/// "brick_size" or "tolerance"): what() is "FIELD: DETAIL". A command that set the field from a flag
/// reports the flag instead of the field (tools/option_flags.h).
class OptionError : public ValueError {
public:
    OptionError(std::string field, const std::string& detail)
        : ValueError(field + ": " + detail), mField(std::move(field)), mDetail(detail)
    {
    }
    const std::string& field() const { return mField; }
    const std::string& detail() const { return mDetail; }

private:
    std::string mField, mDetail;
};

/// OpenGL context creation, shader compilation or a GL call failed.
class GlError : public Error {
public:
    using Error::Error;
};

/// Thrown by BC_CHECK: a broken internal invariant, i.e. a bug, never bad input.
class InvariantError : public std::logic_error {
public:
    using std::logic_error::logic_error;
};

/// A number as messages quote it: up to 6 significant digits, exponent where it helps (1e-05,
/// 65504, 1.7e+308, inf, nan), unlike std::to_string's fixed 6 decimals.
inline std::string numberText(double v)
{
    char buf[32];
    std::snprintf(buf, sizeof buf, "%g", v);
    return buf;
}

namespace detail {
[[noreturn]] void checkFailed(const char* file, int line, const std::string& what);

template <typename A, typename B>
[[noreturn]] void checkOpFailed(const char* file, int line, const char* expr, const A& a,
                                const B& b)
{
    std::ostringstream s;
    s << expr << " with " << a << " and " << b;
    checkFailed(file, line, s.str());
}
}  // namespace detail

}  // namespace brickcast

/// Invariant checks that print the expression (and both values for the comparison forms).
#define BC_CHECK(cond)                                                            \
    do {                                                                          \
        if (!(cond)) ::brickcast::detail::checkFailed(__FILE__, __LINE__, #cond); \
    } while (0)

#define BC_CHECK_OP(a, op, b)                                                                      \
    do {                                                                                           \
        const auto& bcA_ = (a);                                                                    \
        const auto& bcB_ = (b);                                                                    \
        if (!(bcA_ op bcB_))                                                                       \
            ::brickcast::detail::checkOpFailed(__FILE__, __LINE__, #a " " #op " " #b, bcA_, bcB_); \
    } while (0)

#define BC_CHECK_EQ(a, b) BC_CHECK_OP(a, ==, b)
#define BC_CHECK_LE(a, b) BC_CHECK_OP(a, <=, b)
#define BC_CHECK_LT(a, b) BC_CHECK_OP(a, <, b)
