// SPDX-License-Identifier: MIT
// `brickcast view --script FILE`: reading the commands and playing them on the viewer.
#include "gl/gl.h"

#include "tools/view/script.h"

#include "core/error.h"
#include "core/interrupt.h"
#include "tools/option_flags.h"
#include "gl/glfw_context.h"

#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iterator>
#include <sstream>

namespace brickcast::tools {

namespace {

/// One line of a script: its command and the words after it, read in turn. Errors name the file
/// and line.
class ScriptLine {
public:
    ScriptLine(const std::string& path, int number, const std::string& text)
        : mPath(path), mNumber(number), mWords(text)
    {
    }

    /// Reads the command; false for a blank line or a comment.
    bool readCommand() { return (mWords >> mCmd) && mCmd[0] != '#'; }
    const std::string& cmd() const { return mCmd; }
    bool is(const char* name) const { return mCmd == name; }

    /// @throw FormatError "FILE:LINE: @p what".
    [[noreturn]] void fail(const std::string& what) const
    {
        throw FormatError(mPath + ":" + std::to_string(mNumber) + ": " + what);
    }
    /// The next word as a number. @throw FormatError when there is none.
    double number()
    {
        double x;
        if (!(mWords >> x)) fail("'" + mCmd + "' expects a number");
        return x;
    }
    /// The next word as a control point's index. @throw FormatError when it is not one.
    std::size_t index()
    {
        const double i = number();
        if (i < 0 || i != std::floor(i)) fail("'" + mCmd + "' expects a point index");
        return std::size_t(i);
    }
    /// The next word into @p word; false when there is none.
    bool word(std::string& word) { return bool(mWords >> word); }

private:
    const std::string& mPath;
    int mNumber;
    std::istringstream mWords;
    std::string mCmd;
};

/// Plays the commands on the viewer, one line at a time.
class ScriptPlayer {
public:
    ScriptPlayer(ViewState& state, gl::WindowContext& window, const std::function<bool()>& frame)
        : mState(state), mWindow(window), mFrame(frame)
    {
    }

    /// Plays one command. @throw FormatError for an unknown or malformed one.
    void play(ScriptLine& line)
    {
        if (line.is("quit"))
            mState.quit = true;
        else if (!moveCamera(line) && !runFrames(line) && !editTransferFunction(line) &&
                 !setOption(line))
            line.fail("unknown command '" + line.cmd() +
                      "' (orbit, pan, zoom, reset, fit, steps, frames, refine, resize, budget, "
                      "screenshot, tf, tf-add, tf-remove, "
                      "mesh, method, m, tol, display, quit)");
    }

private:
    // Each plays its own commands and returns false for any other.
    /// orbit, pan, zoom, reset, fit.
    bool moveCamera(ScriptLine& line);
    /// steps, frames, refine, resize, budget, screenshot.
    bool runFrames(ScriptLine& line);
    /// tf, tf-add, tf-remove.
    bool editTransferFunction(ScriptLine& line);
    /// method, m, tol, display.
    bool setOption(ScriptLine& line);
    /// resize W H: waits for the window to follow, then a frame.
    void resize(ScriptLine& line);
    /// Whether the refinement has work left: a pending restart or an unfinished render.
    bool refining() const { return mState.dirty || !mState.render->done(); }

    ViewState& mState;
    gl::WindowContext& mWindow;
    const std::function<bool()>& mFrame;
};

bool ScriptPlayer::moveCamera(ScriptLine& line)
{
    if (line.is("orbit")) {
        double a = line.number(), b = line.number();
        mState.orbit(a, b);
    } else if (line.is("pan")) {
        double a = line.number(), b = line.number();
        mState.pan(a, b);
    } else if (line.is("zoom")) {
        mState.zoom(line.number());
    } else if (line.is("reset")) {
        mState.reset();
    } else if (line.is("fit")) {
        mState.fit();
    } else {
        return false;
    }
    return true;
}

bool ScriptPlayer::runFrames(ScriptLine& line)
{
    if (line.is("steps")) {
        // N completed iterations, each over as many frames as it takes
        for (int k = int(line.number()); k > 0 && refining(); --k)
            while (!mFrame() && refining()) {
            }
    } else if (line.is("frames")) {
        for (int k = int(line.number()); k > 0; --k) mFrame();
    } else if (line.is("refine")) {
        while (refining()) mFrame();
    } else if (line.is("resize")) {
        resize(line);
    } else if (line.is("budget")) {
        const double ms = line.number();
        if (!(ms > 0)) line.fail("'budget' expects milliseconds per frame > 0");
        mState.frameTarget = ms / 1000;
    } else if (line.is("screenshot")) {
        std::string prefix;
        if (!line.word(prefix)) line.fail("'screenshot' expects a file prefix");
        mState.screenshotPending = prefix;
        mFrame();
    } else {
        return false;
    }
    return true;
}

void ScriptPlayer::resize(ScriptLine& line)
{
    const double w = line.number(), h = line.number();
    if (!(w >= 1 && h >= 1 && w <= 16384 && h <= 16384))
        line.fail("resize: expected a width and height of 1 to 16384 pixels");
    glfwSetWindowSize(mWindow.window(), int(w), int(h));
    // The display answers asynchronously: wait (up to 2 s) for the window to follow.
    const auto t0 = Clock::now();
    int fw = 0, fh = 0;
    do {
        glfwPollEvents();
        glfwGetWindowSize(mWindow.window(), &fw, &fh);
    } while ((fw != int(w) || fh != int(h)) && secondsSince(t0) < 2);
    if (fw != int(w) || fh != int(h))
        line.fail("resize: the window stayed at " + std::to_string(fw) + "x" + std::to_string(fh));
    mFrame();
}

bool ScriptPlayer::editTransferFunction(ScriptLine& line)
{
    if (line.is("tf")) {
        // tf INDEX VALUE R G B ABSORPTION: edit one control point
        const double i = line.number(), value = line.number(), r = line.number(), g = line.number(),
                     b = line.number(), a = line.number();
        std::vector<TfPoint> pts = mState.scene.transferFunction.points();
        if (i < 0 || std::size_t(i) >= pts.size())
            line.fail("tf: no point " + std::to_string(int(i)) + " (the transfer function has " +
                      std::to_string(pts.size()) + ")");
        pts[std::size_t(i)] = {value, {r, g, b}, a};
        try {
            mState.setTransferFunction(TransferFunction(pts));
        } catch (const ValueError& e) {
            line.fail(e.what());
        }
    } else if (line.is("tf-add") || line.is("tf-remove")) {
        const std::size_t i = line.index();
        try {
            if (line.is("tf-add"))
                mState.addTfPoint(i);
            else
                mState.removeTfPoint(i);
        } catch (const ValueError& e) {
            line.fail(line.cmd() + ": " + e.what());
        }
    } else {
        return false;
    }
    return true;
}

bool ScriptPlayer::setOption(ScriptLine& line)
{
    if (line.is("method") || line.is("m") || line.is("tol")) {
        SamplerOptions o = mState.sampler;
        std::string arg;
        if (!line.word(arg)) line.fail("'" + line.cmd() + "' expects a value");
        try {
            if (line.is("method"))
                o.estimator = parseEstimator(arg);
            else if (line.is("m"))
                o.m = std::size_t(std::stoull(arg));
            else
                o.tolerance = std::stod(arg);
            mState.setSampler(o);
        } catch (const OptionError& e) {
            line.fail(optionMessage("view", e));
        } catch (const std::exception& e) {
            line.fail(e.what());
        }
    } else if (line.is("mesh")) {
        // mesh INDEX on|off: show or hide one of the scene's meshes
        const std::size_t i = line.index();
        std::string state;
        if (!line.word(state) || (state != "on" && state != "off")) line.fail("mesh: expected INDEX on|off");
        try {
            mState.setMeshVisible(i, state == "on");
        } catch (const ValueError& e) {
            line.fail(std::string("mesh: ") + e.what());
        }
    } else if (line.is("display")) {
        std::string mode;
        line.word(mode);
        const auto it = std::find(std::begin(kDisplayNames), std::end(kDisplayNames), mode);
        if (it == std::end(kDisplayNames))
            line.fail("display: expected image, error, quadtree or lod");
        mState.display = int(it - std::begin(kDisplayNames));
        mFrame();
    } else {
        return false;
    }
    return true;
}

}  // namespace

void playScript(ViewState& v, const std::string& path, gl::WindowContext& window,
                const std::function<bool()>& frame)
{
    std::ifstream in(path);
    if (!in) throw IoError(path + ": cannot open the script");
    ScriptPlayer player(v, window, frame);
    std::string text;
    int n = 0;
    while (std::getline(in, text) && !v.quit) {
        ++n;
        checkInterrupt();
        ScriptLine line(path, n, text);
        if (!line.readCommand()) continue;
        player.play(line);
        glfwPollEvents();
        if (glfwWindowShouldClose(window.window())) v.quit = true;
    }
}

}  // namespace brickcast::tools
