// SPDX-License-Identifier: MIT
// `brickcast view SCENE|STORE`: the large-data viewer (docs/viewer.md). A GLFW window shows the
// adaptive sampler's latest reconstruction while it refines, one sampler iteration per frame; any
// camera, transfer-function or sampler change restarts the loop from the initial grid. Mouse: left
// drag orbits, right drag pans, the wheel zooms; a Dear ImGui HUD shows the counters and edits the
// transfer function and the sampler. `--script FILE` plays the same actions from a file (tests).
#include "tools/cli_common.h"
#include "tools/commands.h"
#include "tools/render_job.h"

#include "bricking/brick_store.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "core/interrupt.h"
#include "gl/gl.h"
#include "gl/glfw_context.h"
#include "image/image_io.h"
#include "render/render_volume.h"
#include "sampler/progressive_render.h"
#include "scene/scene.h"

#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>
#include <backends/imgui_impl_glfw.h>
#include <backends/imgui_impl_opengl3.h>
#include <imgui.h>

#include <algorithm>
#include <cfloat>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <optional>
#include <sstream>

namespace brickcast::tools {

namespace {

namespace fs = std::filesystem;

const char* kHelp =
    "keys: left drag orbit, right drag pan, wheel zoom, R reset camera, F fit the volume,\n"
    "      S screenshot (view_NNNN.exr/.png/.json), H this help, Q or Esc quit\n";

/// The finite values of a store's coarsest level, sorted (empty, with a warning, when that level
/// cannot be read: the render then reports the bricks).
std::vector<double> coarsestValues(const BrickStore& store)
{
    std::vector<double> v;
    try {
        Volume coarse = readStoreLevel(store, int(store.info().levels.size()) - 1);
        for (std::size_t i = 0; i < coarse.voxelCount(); ++i)
            if (std::isfinite(coarse.value(i))) v.push_back(coarse.value(i));
    } catch (const FormatError& e) {
        std::printf("warning: %s; no histogram, and a default transfer function from the value range only\n", e.what());
    }
    std::sort(v.begin(), v.end());
    return v;
}

/// A scene for a store opened directly: the default camera and a transfer function from the
/// store's range and @p values (its coarsest level): transparent below the median, then a ramp
/// to opaque white at the maximum.
Scene sceneForStore(const std::string& path, const StoreInfo& info, const std::vector<double>& values)
{
    const double lo = info.valueMin, hi = info.valueMax > info.valueMin ? info.valueMax : info.valueMin + 1;
    double start = values.empty() ? lo + 0.5 * (hi - lo) : values[values.size() / 2];
    start = std::clamp(start, lo, lo + 0.9 * (hi - lo));
    Scene s;
    s.volume.kind = VolumeSource::Kind::Store;
    s.volume.store = path;
    // Absorption per world unit: opaque within a tenth of the box at the top of the range.
    s.transferFunction = TransferFunction({{start, {0, 0, 0}, 0},
                                           {start + 0.5 * (hi - start), {6, 5, 4}, 8},
                                           {hi, {30, 30, 30}, 30}});
    s.camera = defaultCamera();
    s.width = 512;
    s.height = 512;
    return s;
}

/// Adds @p x to a 64-bin histogram over [lo, hi]; non-finite values are left out.
void addToHistogram(std::vector<float>& h, double x, double lo, double hi)
{
    if (std::isfinite(x)) h[std::size_t(std::clamp(int((x - lo) / (hi - lo) * 64), 0, 63))] += 1;
}

struct View {
    Scene scene;
    Camera home;
    SamplerOptions sampler;
    OutOfCoreOptions budgets;
    std::unique_ptr<ProgressiveRender> render;
    bool dirty = true;  ///< the camera changed: restart before the next iteration
    int screenshots = 0;
    bool quit = false;
    bool verbose = false;
    int display = 0;  ///< 0 reconstruction, 1 error density, 2 quadtree
    std::size_t failedReported = 0;
    std::string scenePath = "view_scene.json";  ///< where the editor saves and loads the scene
    std::vector<float> histogram;               ///< log counts of the values (a store's coarsest level); empty until known
    double valueMin = 0, valueMax = 1;

    void setTransferFunction(const TransferFunction& tf)
    {
        scene.transferFunction = tf;
        dirty = true;
    }

    void setSampler(const SamplerOptions& o)
    {
        render->setOptions(o);
        sampler = o;
        dirty = true;
    }

    void restart()
    {
        render->begin(scene, scene.camera);
        dirty = false;
        if (verbose) std::printf("restart: iteration counter reset\n");
    }

    /// One sampler iteration (restarting first after a change); false when already done.
    bool step()
    {
        if (dirty) restart();
        if (render->done()) return false;
        auto t0 = std::chrono::steady_clock::now();
        IterationStats st = render->step();
        if (const BrickedRaycaster* br = render->outOfCore(); br && br->failedBricks().size() != failedReported) {
            failedReported = br->failedBricks().size();
            std::printf("bricks failed to load: %zu (shown in the HUD; they read their minimum): %s\n", failedReported,
                        br->failedBricks().back().message.c_str());
        }
        const double ms = 1e3 * std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        if (verbose)
            std::printf("iteration %d: %llu rays, eta_rel %.4g, %.1f ms%s\n", st.iteration, (unsigned long long)st.rays,
                        st.etaRel, ms, st.done ? (" (" + st.stopReason + ")").c_str() : "");
        return true;
    }

    void orbit(double yawDeg, double pitchDeg)
    {
        Camera& c = scene.camera;
        glm::dvec3 off = c.position - c.lookAt;
        const glm::dvec3 up = glm::normalize(c.up);
        const double r = glm::length(off);
        glm::dvec3 d = off / r;
        const double yaw = glm::radians(yawDeg);
        // Rotate about the up axis (Rodrigues), then tilt towards it, never past it.
        d = d * std::cos(yaw) + glm::cross(up, d) * std::sin(yaw) + up * glm::dot(up, d) * (1 - std::cos(yaw));
        const double elevation = std::asin(std::clamp(glm::dot(d, up), -1.0, 1.0));
        const double target = std::clamp(elevation + glm::radians(pitchDeg), glm::radians(-85.0), glm::radians(85.0));
        glm::dvec3 flat = d - up * glm::dot(d, up);
        if (glm::length(flat) < 1e-9) flat = glm::dvec3(1, 0, 0);
        flat = glm::normalize(flat);
        d = flat * std::cos(target) + up * std::sin(target);
        c.position = c.lookAt + r * d;
        dirty = true;
    }

    void pan(double fx, double fy)
    {
        Camera& c = scene.camera;
        CameraFrame f = CameraFrame::make(c, scene.width, scene.height);
        const double dist = glm::length(c.position - c.lookAt);
        const double h = c.projection == Projection::Orthographic ? c.orthoHeight : 2 * dist * f.halfHeight;
        const glm::dvec3 shift = (-fx * h * double(scene.width) / scene.height) * f.right + (fy * h) * f.up;
        c.position += shift;
        c.lookAt += shift;
        dirty = true;
    }

    void zoom(double factor)
    {
        Camera& c = scene.camera;
        if (c.projection == Projection::Orthographic) c.orthoHeight = std::clamp(c.orthoHeight * factor, 1e-3, 100.0);
        else c.position = c.lookAt + (c.position - c.lookAt) * std::clamp(factor, 1e-3, 1e3);
        dirty = true;
    }

    void reset()
    {
        scene.camera = home;
        dirty = true;
    }

    /// The default camera's direction, at the distance that frames the whole volume box.
    void fit()
    {
        Camera c = scene.camera;
        c.lookAt = {0, 0, 0};
        glm::dvec3 dir = glm::normalize(scene.camera.position - scene.camera.lookAt);
        const double radius = 0.5 * std::sqrt(3.0);  // the box's longest side is 1
        const double half = glm::radians(std::min(c.fovY, 170.0) / 2);
        c.position = dir * (radius / std::sin(half));
        if (c.projection == Projection::Orthographic) c.orthoHeight = 2 * radius;
        scene.camera = c;
        dirty = true;
    }

    /// The current image as EXR and PNG plus the scene file that reproduces it with
    /// `brickcast render FILE --sampler ... --tol ...`.
    void screenshot(const std::string& prefix)
    {
        Image img = samplerImage(render->sampler());
        writeExr(img, prefix + ".exr");
        writePng(img, prefix + ".png");
        writeTextAtomically(prefix + ".json", scene.toJson().dump(2) + "\n");
        std::printf("screenshot %s.exr %s.png %s.json (brickcast render %s.json --sampler %s --m %zu --tol %g)\n",
                    prefix.c_str(), prefix.c_str(), prefix.c_str(), prefix.c_str(), estimatorName(sampler.estimator),
                    sampler.m, sampler.tolerance);
    }
};

/// Plays a script: one command per line (# comments): orbit YAW PITCH (degrees), pan FX FY
/// (fractions of the view), zoom FACTOR, reset, fit, steps N, refine (until done), screenshot
/// PREFIX, quit. Errors name the file and line.
void runScript(View& v, const std::string& path, gl::WindowContext& window, const std::function<void()>& draw)
{
    std::ifstream in(path);
    if (!in) throw IoError(path + ": cannot open the script");
    std::string line;
    int n = 0;
    while (std::getline(in, line) && !v.quit) {
        ++n;
        checkInterrupt();
        std::istringstream ls(line);
        std::string cmd;
        if (!(ls >> cmd) || cmd[0] == '#') continue;
        auto fail = [&](const std::string& what) { throw FormatError(path + ":" + std::to_string(n) + ": " + what); };
        auto num = [&]() {
            double x;
            if (!(ls >> x)) fail("'" + cmd + "' expects a number");
            return x;
        };
        if (cmd == "orbit") {
            double a = num(), b = num();
            v.orbit(a, b);
        } else if (cmd == "pan") {
            double a = num(), b = num();
            v.pan(a, b);
        } else if (cmd == "zoom") {
            v.zoom(num());
        } else if (cmd == "reset") {
            v.reset();
        } else if (cmd == "fit") {
            v.fit();
        } else if (cmd == "steps") {
            for (int k = int(num()); k > 0 && v.step(); --k) draw();
        } else if (cmd == "refine") {
            while (v.step()) draw();
        } else if (cmd == "screenshot") {
            std::string prefix;
            if (!(ls >> prefix)) fail("'screenshot' expects a file prefix");
            if (v.dirty) v.restart();
            v.screenshot(prefix);
        } else if (cmd == "tf") {
            // tf INDEX VALUE R G B ABSORPTION: edit one control point
            const double i = num(), value = num(), r = num(), g = num(), b = num(), a = num();
            std::vector<TfPoint> pts = v.scene.transferFunction.points();
            if (i < 0 || std::size_t(i) >= pts.size())
                fail("tf: no point " + std::to_string(int(i)) + " (the transfer function has " + std::to_string(pts.size()) + ")");
            pts[std::size_t(i)] = {value, {r, g, b}, a};
            try {
                v.setTransferFunction(TransferFunction(pts));
            } catch (const ValueError& e) {
                fail(e.what());
            }
        } else if (cmd == "method" || cmd == "m" || cmd == "tol") {
            SamplerOptions o = v.sampler;
            std::string arg;
            if (!(ls >> arg)) fail("'" + cmd + "' expects a value");
            try {
                if (cmd == "method") o.estimator = parseEstimator(arg);
                else if (cmd == "m") o.m = std::size_t(std::stoull(arg));
                else o.tolerance = std::stod(arg);
                v.setSampler(o);
            } catch (const std::exception& e) {
                fail(e.what());
            }
        } else if (cmd == "display") {
            std::string mode;
            ls >> mode;
            if (mode == "image") v.display = 0;
            else if (mode == "error") v.display = 1;
            else if (mode == "quadtree") v.display = 2;
            else fail("display: expected image, error or quadtree");
            draw();
        } else if (cmd == "quit") {
            v.quit = true;
        } else {
            fail("unknown command '" + cmd +
                 "' (orbit, pan, zoom, reset, fit, steps, refine, screenshot, tf, method, m, tol, display, quit)");
        }
        glfwPollEvents();
        if (glfwWindowShouldClose(window.window())) v.quit = true;
    }
}

}  // namespace

int runView(const std::vector<std::string>& args)
{
    CLI::App app{"Interactive viewer: the adaptive sampler refines while you look; any camera change restarts it.\n" +
                     std::string(kHelp),
                 "brickcast view"};
    std::string input, script, method = "fem";
    std::optional<int> width, height;
    double tol = 1e-3;
    std::size_t m = 1000, gpuBudget = 512, hostBudget = 1024;
    bool debugGl = kDebugGlDefault;
    app.add_option("input", input, "scene file (JSON) or brick store folder")->required();
    app.add_option("--width", width, "window and image width (default: the scene's)");
    app.add_option("--height", height, "window and image height (default: the scene's)");
    app.add_option("--sampler", method, "fem, levoy or uniform")->capture_default_str();
    app.add_option("--m", m, "leaves refined per iteration")->capture_default_str();
    app.add_option("--tol", tol, "refine until the estimated eta_rel is below this (0: pixel accuracy)")->capture_default_str();
    app.add_option("--gpu-budget", gpuBudget, "brick stores: MiB for the GPU brick pool")->capture_default_str();
    app.add_option("--host-budget", hostBudget, "brick stores: MiB for decompressed bricks in RAM")->capture_default_str();
    app.add_option("--script", script, "play commands from FILE instead of waiting for input, then exit");
    app.add_flag("--debug-gl", debugGl, "KHR_debug context");
    if (int rc = parseArgs(app, args); rc >= 0) return rc;

    View v;
    // A store's coarsest level is read once: for the default transfer function and the histogram.
    std::unique_ptr<BrickStore> store;
    std::vector<double> coarse;
    if (fs::is_directory(input)) {
        store = BrickStore::open(input);
        coarse = coarsestValues(*store);
        v.scene = sceneForStore(input, store->info(), coarse);
    } else {
        v.scene = Scene::load(input);
        if (v.scene.volume.kind == VolumeSource::Kind::Store) {
            store = BrickStore::open(v.scene.volume.store);
            coarse = coarsestValues(*store);
        }
    }
    if (width) v.scene.width = *width;
    if (height) v.scene.height = *height;
    v.home = v.scene.camera;
    v.sampler.estimator = parseEstimator(method);
    v.sampler.m = m;
    v.sampler.tolerance = tol;
    v.sampler.validate();
    v.budgets.gpuBudgetBytes = gpuBudget << 20;
    v.budgets.hostBudgetBytes = hostBudget << 20;
    // A brick that fails mid-session is reported in the HUD and read as its minimum; the viewer
    // keeps running.
    v.budgets.tolerateMissing = true;
    v.verbose = !script.empty();

    if (!fs::is_directory(input)) v.scenePath = input;
    if (store) {
        const StoreInfo& info = store->info();
        v.valueMin = info.valueMin;
        v.valueMax = info.valueMax > info.valueMin ? info.valueMax : info.valueMin + 1;
        v.histogram.assign(64, 0.0f);
        for (double x : coarse) addToHistogram(v.histogram, x, v.valueMin, v.valueMax);
        for (float& h : v.histogram) h = std::log1p(h);
        store.reset();  // the renderer opens its own
    }

    gl::WindowContext window(v.scene.width, v.scene.height, "brickcast view — " + input, debugGl);
    std::printf("brickcast view: %s, GL %s\n%s", window.renderer().c_str(), window.version().c_str(), kHelp);
    v.render = std::make_unique<ProgressiveRender>(v.sampler, false, v.budgets);

    // The reconstruction goes to the window through a texture blitted from a framebuffer.
    GLuint tex = 0, fbo = 0;
    glCreateTextures(GL_TEXTURE_2D, 1, &tex);
    glTextureStorage2D(tex, 1, GL_RGBA8, v.scene.width, v.scene.height);
    glCreateFramebuffers(1, &fbo);
    glNamedFramebufferTexture(fbo, GL_COLOR_ATTACHMENT0, tex, 0);
    struct Release {
        GLuint t, f;
        ~Release() { glDeleteFramebuffers(1, &f), glDeleteTextures(1, &t); }
    } release{tex, fbo};
    // Dear ImGui after our own callbacks, which its GLFW backend chains to.
    struct Input {
        View* v;
        double x = 0, y = 0;
        bool left = false, right = false;
    } input_{&v};
    glfwSetWindowUserPointer(window.window(), &input_);
    glfwSetScrollCallback(window.window(), [](GLFWwindow* w, double, double dy) {
        if (ImGui::GetCurrentContext() && ImGui::GetIO().WantCaptureMouse) return;
        static_cast<Input*>(glfwGetWindowUserPointer(w))->v->zoom(std::pow(0.9, dy));
    });
    glfwSetKeyCallback(window.window(), [](GLFWwindow* w, int key, int, int action, int) {
        if (action != GLFW_PRESS || (ImGui::GetCurrentContext() && ImGui::GetIO().WantCaptureKeyboard)) return;
        View& vv = *static_cast<Input*>(glfwGetWindowUserPointer(w))->v;
        if (key == GLFW_KEY_Q || key == GLFW_KEY_ESCAPE) vv.quit = true;
        else if (key == GLFW_KEY_R) vv.reset();
        else if (key == GLFW_KEY_F) vv.fit();
        else if (key == GLFW_KEY_H) std::printf("%s", kHelp);
        else if (key == GLFW_KEY_S) {
            char name[32];
            std::snprintf(name, sizeof name, "view_%04d", vv.screenshots++);
            vv.screenshot(name);
        }
    });
    IMGUI_CHECKVERSION();
    ImGui::CreateContext();
    ImGui::GetIO().IniFilename = nullptr;
    ImGui_ImplGlfw_InitForOpenGL(window.window(), true);
    ImGui_ImplOpenGL3_Init("#version 450");
    struct ImGuiShutdown {
        ~ImGuiShutdown()
        {
            ImGui_ImplOpenGL3_Shutdown();
            ImGui_ImplGlfw_Shutdown();
            ImGui::DestroyContext();
        }
    } imguiShutdown;
    const std::string glRenderer = window.renderer();
    auto hud = [&]() {
        ImGui_ImplOpenGL3_NewFrame();
        ImGui_ImplGlfw_NewFrame();
        ImGui::NewFrame();
        ImGui::SetNextWindowPos(ImVec2(8, 8), ImGuiCond_FirstUseEver);
        ImGui::SetNextWindowBgAlpha(0.75f);
        if (ImGui::Begin("brickcast")) {
            const IterationStats& st = v.render->sampler().last();
            ImGui::Text("iteration %d%s", st.iteration, st.done ? (" (" + st.stopReason + ")").c_str() : " (refining)");
            ImGui::Text("rays %llu  samples %llu", (unsigned long long)st.rays, (unsigned long long)st.samples);
            ImGui::Text("estimated eta_rel %.4g", st.etaRel);
            if (const BrickedRaycaster* br = v.render->outOfCore()) {
                const OutOfCoreStats& o = br->stats();
                ImGui::Text("bricks resident %zu / %d slots", br->pool().residentRecords().size(), o.gpuSlots);
                ImGui::Text("requested %llu  loaded %llu  evicted %llu", (unsigned long long)o.bricksRequested,
                            (unsigned long long)o.bricksLoaded, (unsigned long long)o.bricksEvicted);
                ImGui::Text("budgets: GPU %zu MiB, host %zu MiB", v.budgets.gpuBudgetBytes >> 20, v.budgets.hostBudgetBytes >> 20);
                if (!br->failedBricks().empty())
                    ImGui::TextColored(ImVec4(1, 0.4f, 0.3f, 1), "%zu bricks failed to load", br->failedBricks().size());
            }
            ImGui::Text("GL: %s", glRenderer.c_str());
            ImGui::Separator();
            SamplerOptions o = v.sampler;
            int uiMethod = int(o.estimator);
            bool changed = ImGui::Combo("method", &uiMethod, "fem\0levoy\0uniform\0");
            int uiM = int(o.m);
            changed |= ImGui::InputInt("m", &uiM, 100, 1000);
            float uiTol = float(o.tolerance);
            changed |= ImGui::InputFloat("tolerance", &uiTol, 0, 0, "%.1e");
            if (changed && uiM >= 1 && uiTol >= 0) {
                o.estimator = Estimator(uiMethod);
                o.m = std::size_t(uiM);
                o.tolerance = uiTol;
                v.setSampler(o);
            }
            ImGui::RadioButton("image", &v.display, 0);
            ImGui::SameLine();
            ImGui::RadioButton("error density", &v.display, 1);
            ImGui::SameLine();
            ImGui::RadioButton("quadtree", &v.display, 2);
        }
        ImGui::End();
        ImGui::SetNextWindowPos(ImVec2(8, 260), ImGuiCond_FirstUseEver);
        ImGui::SetNextWindowBgAlpha(0.75f);
        if (ImGui::Begin("transfer function")) {
            if (v.histogram.empty() && v.render->inCoreVolume()) {
                // In core: the volume the renderer loaded, once.
                const RenderVolume& rv = *v.render->inCoreVolume();
                v.valueMin = rv.sourceStats().min;
                v.valueMax = rv.sourceStats().max > v.valueMin ? rv.sourceStats().max : v.valueMin + 1;
                v.histogram.assign(64, 0.0f);
                for (std::size_t i = 0; i < rv.volume().voxelCount(); ++i)
                    addToHistogram(v.histogram, rv.volume().value(i), v.valueMin, v.valueMax);
                for (float& h : v.histogram) h = std::log1p(h);
            }
            ImGui::PlotHistogram("##histogram", v.histogram.data(), int(v.histogram.size()), 0, "values (log count)", 0.0f,
                                 FLT_MAX, ImVec2(260, 60));
            std::vector<TfPoint> pts = v.scene.transferFunction.points();
            bool edited = false;
            for (std::size_t i = 0; i < pts.size(); ++i) {
                ImGui::PushID(int(i));
                float value = float(pts[i].value), a = float(pts[i].absorption);
                float e[3] = {float(pts[i].emission[0]), float(pts[i].emission[1]), float(pts[i].emission[2])};
                const float lo = float(i == 0 ? v.valueMin : pts[i - 1].value), hi = float(i + 1 == pts.size() ? v.valueMax : pts[i + 1].value);
                edited |= ImGui::SliderFloat("value", &value, lo, hi);
                edited |= ImGui::DragFloat3("emission", e, 0.05f, 0.0f, 1e4f);
                edited |= ImGui::DragFloat("absorption", &a, 0.05f, 0.0f, 1e4f);
                pts[i] = {value, {e[0], e[1], e[2]}, a};
                ImGui::PopID();
            }
            if (edited) {
                try {
                    v.setTransferFunction(TransferFunction(pts));
                } catch (const ValueError&) {
                    // positions must stay strictly increasing: keep the last valid function
                }
            }
            if (ImGui::Button("save scene")) writeTextAtomically(v.scenePath, v.scene.toJson().dump(2) + "\n");
            ImGui::SameLine();
            if (ImGui::Button("load scene") && fs::is_regular_file(v.scenePath)) {
                Scene loaded = Scene::load(v.scenePath);
                v.setTransferFunction(loaded.transferFunction);
            }
            ImGui::SameLine();
            ImGui::TextUnformatted(v.scenePath.c_str());
        }
        ImGui::End();
        ImGui::Render();
        ImGui_ImplOpenGL3_RenderDrawData(ImGui::GetDrawData());
    };

    std::vector<std::uint8_t> rgba;
    // Display only: sRGB by table (16384 steps of linear: under a quarter of a level near black),
    // a per-pixel pow() would cost more than the frame.
    std::vector<std::uint8_t> srgb(16385);
    for (std::size_t i = 0; i < srgb.size(); ++i) srgb[i] = srgbEncode(float(double(i) / 16384.0));
    auto encode = [&](double c) { return srgb[std::size_t(std::clamp(c, 0.0, 1.0) * 16384.0 + 0.5)]; };
    auto draw = [&]() {
        auto t0 = std::chrono::steady_clock::now();
        const int w = v.scene.width, h = v.scene.height;
        rgba.resize(std::size_t(w) * h * 4);
        if (v.display == 0) {
            const auto& img = v.render->sampler().image();
            for (int y = 0; y < h; ++y)  // image rows run top down, GL rows bottom up
                for (int x = 0; x < w; ++x) {
                    const glm::dvec4& c = img[std::size_t(h - 1 - y) * w + x];
                    std::uint8_t* p = &rgba[(std::size_t(y) * w + x) * 4];
                    p[0] = encode(c.r), p[1] = encode(c.g), p[2] = encode(c.b), p[3] = 255;
                }
        } else {
            // Error density (log scale over six decades below its maximum) or the quadtree.
            Image img = v.display == 1 ? samplerImage(v.render->sampler()) : quadtreeOverlay(v.render->sampler());
            const auto& ed = img.channel("error_density");
            const float top = ed.empty() ? 1.0f : *std::max_element(ed.begin(), ed.end());
            for (int y = 0; y < h; ++y)
                for (int x = 0; x < w; ++x) {
                    const std::size_t q = std::size_t(h - 1 - y) * w + x;
                    std::uint8_t* p = &rgba[(std::size_t(y) * w + x) * 4];
                    if (v.display == 1) {
                        const double t = top > 0 && ed[q] > 0 ? std::clamp(1.0 + std::log10(double(ed[q]) / double(top)) / 6.0, 0.0, 1.0) : 0.0;
                        p[0] = encode(t), p[1] = encode(t * t), p[2] = encode(0.2 * t), p[3] = 255;
                    } else {
                        p[0] = encode(img.channel("R")[q]), p[1] = encode(img.channel("G")[q]), p[2] = encode(img.channel("B")[q]);
                        p[3] = 255;
                    }
                }
        }
        glTextureSubImage2D(tex, 0, 0, 0, w, h, GL_RGBA, GL_UNSIGNED_BYTE, rgba.data());
        int fw = 0, fh = 0;
        glfwGetFramebufferSize(window.window(), &fw, &fh);
        glBlitNamedFramebuffer(fbo, 0, 0, 0, w, h, 0, 0, fw, fh, GL_COLOR_BUFFER_BIT, GL_LINEAR);
        hud();
        glfwSwapBuffers(window.window());
        gl::checkErrors("viewer frame");
        if (v.verbose)
            std::printf("frame: reconstruction and display %.1f ms\n",
                        1e3 * std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    };

    if (!script.empty()) {
        runScript(v, script, window, draw);
        return 0;
    }

    // Interactive: one sampler iteration per frame while refining, events in between.
    bool idleDrawn = false;
    while (!v.quit && !glfwWindowShouldClose(window.window()) && !interruptRequested().load()) {
        if (v.dirty || !v.render->done()) {
            glfwPollEvents();
        } else {
            if (!idleDrawn) draw(), idleDrawn = true;
            glfwWaitEventsTimeout(0.1);
        }
        double x, y;
        glfwGetCursorPos(window.window(), &x, &y);
        const bool left = glfwGetMouseButton(window.window(), GLFW_MOUSE_BUTTON_LEFT) == GLFW_PRESS;
        const bool right = glfwGetMouseButton(window.window(), GLFW_MOUSE_BUTTON_RIGHT) == GLFW_PRESS;
        const bool ui = ImGui::GetIO().WantCaptureMouse;
        if (left && input_.left && !ui) v.orbit(-(x - input_.x) * 0.4, (y - input_.y) * 0.4);
        if (right && input_.right && !ui) v.pan((x - input_.x) / v.scene.height, (y - input_.y) / v.scene.height);
        input_.x = x, input_.y = y, input_.left = left, input_.right = right;
        if (v.step()) {
            draw();
            idleDrawn = false;
        }
    }
    return 0;
}

}  // namespace brickcast::tools
