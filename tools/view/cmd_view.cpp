// SPDX-License-Identifier: MIT
// `brickcast view SCENE|STORE`: the large-data viewer (docs/viewer.md). A GLFW window shows the
// adaptive sampler's latest reconstruction while it refines. Each frame gives the sampler a slice
// of time (AdaptiveSampler::advance) so the window keeps its frame rate however large an
// iteration is; on brick stores rays never wait for bricks (StreamingPointEvaluator): coarser
// levels stand in for the first image while the bricks stream. Any camera, transfer-function or
// sampler change restarts the loop from the initial grid. Mouse: left drag orbits, right drag pans,
// the wheel zooms; a Dear ImGui HUD shows the counters and edits the transfer function and the
// sampler. `--script FILE` plays the same actions from a file (tests, measurements).
#include "tools/cli_common.h"
#include "tools/commands.h"
#include "tools/view/histogram.h"
#include "tools/view/lod_map.h"
#include "tools/view/scene_input.h"
#include "tools/view/script.h"
#include "tools/view/view_state.h"
#include "app/render_job.h"

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/interrupt.h"
#include "core/stopwatch.h"
#include "gl/gl.h"
#include "gl/glfw_context.h"
#include "image/image_io.h"
#include "render/render_volume.h"
#include "app/progressive_render.h"
#include "scene/scene.h"
#include "shaders/raycast_layout.h"

#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>
#include <backends/imgui_impl_glfw.h>
#include <backends/imgui_impl_opengl3.h>
#include <imgui.h>

#include <algorithm>
#include <cfloat>
#include <chrono>
#include <climits>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <optional>

namespace brickcast::tools {

namespace {

namespace fs = std::filesystem;

const char* kHelp =
    "keys: left drag orbit, right drag pan, wheel zoom, R reset camera, F fit the volume,\n"
    "      D next display (image, error density, quadtree, level of detail),\n"
    "      S screenshot (view_NNNN.exr/.png/.json), H help overlay, Q or Esc quit\n";



}  // namespace

int runView(const std::vector<std::string>& args)
{
    CLI::App app{"Interactive viewer: the adaptive sampler refines while you look; any camera change restarts it.\n" +
                     std::string(kHelp),
                 "brickcast view"};
    std::string input, script, method = "fem", lod;
    std::optional<int> width, height;
    double tol = 1e-3, frameMs = 33;
    std::size_t m = 1000, gpuBudget = 512, hostBudget = 1024;
    bool debugGl = kDebugGlDefault;
    app.add_option("input", input, "scene file (JSON) or brick store folder")->required();
    app.add_option("--width", width, "window and image width (default: the scene's)");
    app.add_option("--height", height, "window and image height (default: the scene's)");
    app.add_option("--sampler", method, "fem, levoy or uniform")->capture_default_str();
    app.add_option("--m", m, "leaves refined per iteration")
        ->capture_default_str()
        ->transform(wholeNumber(1));
    app.add_option("--tol", tol, "refine until the estimated eta_rel is below this (0: pixel accuracy)")->capture_default_str();
    app.add_option("--frame-ms", frameMs, "milliseconds per frame the refinement's slices aim at")
        ->check(CLI::Range(1.0, 1000.0))
        ->capture_default_str();
    app.add_option("--lod", lod, "brick stores: level of detail, full or footprint (default: the scene's; footprint for a store opened directly)")
        ->check(CLI::IsMember({"full", "footprint"}));
    app.add_option("--gpu-budget", gpuBudget, "brick stores: MiB for the GPU brick pool")
        ->capture_default_str()
        ->transform(wholeNumber(0, kMaxMiB));
    app.add_option("--host-budget", hostBudget, "brick stores: MiB for decompressed bricks in RAM")
        ->capture_default_str()
        ->transform(wholeNumber(0, kMaxMiB));
    app.add_option("--script", script, "play commands from FILE instead of waiting for input, then exit");
    app.add_flag("--debug-gl", debugGl, "KHR_debug context");
    if (int rc = parseArgs(app, args); rc >= 0) return rc;

    ViewState v;
    openViewInput(v, input);
    if (!lod.empty()) {
        if (v.scene.volume.kind != VolumeSource::Kind::Store)
            throw ValueError("--lod applies to brick stores; " + input + " renders an in-core volume");
        v.scene.volume.lod = lod;
    }
    if (width) v.scene.width = *width;
    if (height) v.scene.height = *height;
    v.home = v.scene.camera;
    v.sampler.estimator = parseEstimator(method);
    v.sampler.m = m;
    v.sampler.tolerance = tol;
    v.sampler.validate();
    v.frameTarget = frameMs / 1000;
    v.budgets.gpuBudgetBytes = gpuBudget << 20;
    v.budgets.hostBudgetBytes = hostBudget << 20;
    // A brick that fails mid-session is reported in the HUD and read as its minimum; the viewer
    // keeps running. Rays never wait for bricks: coarser levels stand in while they stream.
    v.budgets.tolerateMissing = true;
    v.budgets.streaming = true;
    v.verbose = !script.empty();

    gl::WindowContext window(v.scene.width, v.scene.height, "brickcast view — " + input, debugGl);
    std::printf("brickcast view: %s, GL %s\n%s", window.renderer().c_str(), window.version().c_str(), kHelp);
    v.render = std::make_unique<ProgressiveRender>(v.sampler, false, v.budgets);
    // The renderer's GL objects go while the window's context is still there.
    struct DropRender {
        ViewState& v;
        ~DropRender() { v.render.reset(); }
    } dropRender{v};

    // The reconstruction goes to the window through a texture blitted from a framebuffer, both
    // remade when the window's size changes: the image follows the window's size in screen
    // coordinates (on a high-density display the blit scales it to the framebuffer).
    struct Target {
        GLuint tex = 0, fbo = 0;
        void make(int w, int h)
        {
            release();
            glCreateTextures(GL_TEXTURE_2D, 1, &tex);
            glTextureStorage2D(tex, 1, GL_RGBA8, w, h);
            glCreateFramebuffers(1, &fbo);
            glNamedFramebufferTexture(fbo, GL_COLOR_ATTACHMENT0, tex, 0);
        }
        void release()
        {
            if (fbo) glDeleteFramebuffers(1, &fbo);
            if (tex) glDeleteTextures(1, &tex);
            tex = fbo = 0;
        }
        ~Target() { release(); }
    } target;
    target.make(v.scene.width, v.scene.height);
    // Dear ImGui after our own callbacks, which its GLFW backend chains to.
    struct Input {
        ViewState* v;
        double x = 0, y = 0;
        bool left = false, right = false;
        int width = 0, height = 0;  ///< the window's size (screen coordinates), as the last resize reported it
    } input_{&v};
    input_.width = v.scene.width;
    input_.height = v.scene.height;
    glfwSetWindowUserPointer(window.window(), &input_);
    glfwSetWindowSizeCallback(window.window(), [](GLFWwindow* w, int newWidth, int newHeight) {
        Input& in = *static_cast<Input*>(glfwGetWindowUserPointer(w));
        in.width = newWidth, in.height = newHeight;
    });
    glfwSetScrollCallback(window.window(), [](GLFWwindow* w, double, double dy) {
        if (ImGui::GetCurrentContext() && ImGui::GetIO().WantCaptureMouse) return;
        static_cast<Input*>(glfwGetWindowUserPointer(w))->v->zoom(std::pow(0.9, dy));
    });
    glfwSetKeyCallback(window.window(), [](GLFWwindow* w, int key, int, int action, int) {
        if (action != GLFW_PRESS || (ImGui::GetCurrentContext() && ImGui::GetIO().WantCaptureKeyboard)) return;
        ViewState& vv = *static_cast<Input*>(glfwGetWindowUserPointer(w))->v;
        if (key == GLFW_KEY_Q || key == GLFW_KEY_ESCAPE) vv.quit = true;
        else if (key == GLFW_KEY_R) vv.reset();
        else if (key == GLFW_KEY_F) vv.fit();
        else if (key == GLFW_KEY_D) vv.display = (vv.display + 1) % 4;
        else if (key == GLFW_KEY_H) vv.showHelp = !vv.showHelp;
        else if (key == GLFW_KEY_S) {
            char name[32];
            std::snprintf(name, sizeof name, "view_%04d", vv.screenshots++);
            vv.screenshotPending = name;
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
    double frameSeconds = 0, drawSeconds = 0;  // moving averages, for the HUD and the slices
    auto hud = [&]() {
        ImGui_ImplOpenGL3_NewFrame();
        ImGui_ImplGlfw_NewFrame();
        ImGui::NewFrame();
        ImGui::SetNextWindowPos(ImVec2(8, 8), ImGuiCond_FirstUseEver);
        ImGui::SetNextWindowBgAlpha(0.75f);
        if (ImGui::Begin("brickcast")) {
            const AdaptiveSampler& smp = v.render->sampler();
            const IterationStats& st = smp.last();
            const auto [cast, total] = smp.progress();
            if (smp.done()) ImGui::Text("iteration %d (%s)", st.iteration, st.stopReason.c_str());
            else ImGui::Text("iteration %d: %zu of %zu rays cast", smp.iteration(), cast, total);
            ImGui::Text("rays %llu  samples %llu", (unsigned long long)st.rays, (unsigned long long)st.samples);
            ImGui::Text("estimated eta_rel %.4g", st.etaRel);
            ImGui::Text("frame %.1f ms (%.0f/s), display %.1f ms", 1e3 * frameSeconds, frameSeconds > 0 ? 1 / frameSeconds : 0.0,
                        1e3 * drawSeconds);
            if (const BrickedRaycaster* br = v.render->outOfCore()) {
                const OutOfCoreStats& o = br->stats();
                ImGui::Text("bricks resident %zu / %d slots", br->pool().residentRecords().size(), o.gpuSlots);
                ImGui::Text("requested %llu  loaded %llu  evicted %llu", (unsigned long long)o.bricksRequested,
                            (unsigned long long)o.bricksLoaded, (unsigned long long)o.bricksEvicted);
                if (const StreamingPointEvaluator* se = v.render->streaming(); se && se->queuedBricks())
                    ImGui::Text("streaming: %zu bricks queued%s", se->queuedBricks(), smp.provisional() ? ", coarser levels shown" : "");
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
            ImGui::RadioButton("quadtree", &v.display, 2);
            ImGui::SameLine();
            ImGui::RadioButton("level of detail", &v.display, 3);
            if (v.display == 3)
                ImGui::TextWrapped("level 0 blue ... level %d yellow; hatched: a coarser level stands in; magenta: missing; "
                                   "black: no sample",
                                   v.levels - 1);
        }
        ImGui::End();
        ImGui::SetNextWindowPos(ImVec2(8, 300), ImGuiCond_FirstUseEver);
        ImGui::SetNextWindowBgAlpha(0.75f);
        if (ImGui::Begin("transfer function")) {
            if (v.histogram.empty() && v.render->inCoreVolume()) {
                // In core: the volume the renderer loaded, once.
                const RenderVolume& rv = *v.render->inCoreVolume();
                v.valueMin = rv.sourceStats().min;
                v.valueMax = rv.sourceStats().max > v.valueMin ? rv.sourceStats().max : v.valueMin + 1;
                v.histogram = logHistogram(rv.volume().voxelCount(), [&](std::size_t i) { return rv.volume().value(i); },
                                           v.valueMin, v.valueMax);
            }
            ImGui::PlotHistogram("##histogram", v.histogram.data(), int(v.histogram.size()), 0, "values (log count)", 0.0f,
                                 FLT_MAX, ImVec2(260, 60));
            std::vector<TfPoint> pts = v.scene.transferFunction.points();
            bool edited = false;
            std::optional<std::size_t> add, remove;
            for (std::size_t i = 0; i < pts.size(); ++i) {
                ImGui::PushID(int(i));
                float value = float(pts[i].value), a = float(pts[i].absorption);
                float e[3] = {float(pts[i].emission[0]), float(pts[i].emission[1]), float(pts[i].emission[2])};
                const float lo = float(i == 0 ? v.valueMin : pts[i - 1].value), hi = float(i + 1 == pts.size() ? v.valueMax : pts[i + 1].value);
                edited |= ImGui::SliderFloat("value", &value, lo, hi);
                edited |= ImGui::DragFloat3("emission", e, 0.05f, 0.0f, 1e4f);
                edited |= ImGui::DragFloat("absorption", &a, 0.05f, 0.0f, 1e4f);
                if (ImGui::SmallButton("add after")) add = i;
                ImGui::SameLine();
                if (pts.size() > 2 && ImGui::SmallButton("remove")) remove = i;
                ImGui::Separator();
                pts[i] = {value, {e[0], e[1], e[2]}, a};
                ImGui::PopID();
            }
            try {
                if (add) v.addTfPoint(*add);
                else if (remove) v.removeTfPoint(*remove);
                else if (edited) v.setTransferFunction(TransferFunction(pts));
            } catch (const ValueError&) {
                // positions must stay strictly increasing: keep the last valid function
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
        if (v.showHelp) {
            ImGui::SetNextWindowPos(ImVec2(300, 8), ImGuiCond_FirstUseEver);
            ImGui::SetNextWindowBgAlpha(0.85f);
            if (ImGui::Begin("help (H)", &v.showHelp)) ImGui::TextUnformatted(kHelp);
            ImGui::End();
        }
        ImGui::Render();
        ImGui_ImplOpenGL3_RenderDrawData(ImGui::GetDrawData());
    };

    std::vector<std::uint8_t> rgba;
    // Display only: sRGB by table (16384 steps of linear: under a quarter of a level near black),
    // a per-pixel pow() would cost more than the frame.
    std::vector<std::uint8_t> srgb(16385);
    for (std::size_t i = 0; i < srgb.size(); ++i) srgb[i] = srgbEncode(float(double(i) / 16384.0));
    auto encode = [&](double c) { return srgb[std::size_t(std::clamp(c, 0.0, 1.0) * 16384.0 + 0.5)]; };
    // The texture is rebuilt only when what it shows changed; other frames blit it and draw the HUD.
    std::uint64_t shownVersion = ~std::uint64_t(0);
    int shownDisplay = -1;
    Clock::time_point lodTime{};
    auto upload = [&]() {
        const int w = v.scene.width, h = v.scene.height;
        const std::uint64_t version = v.render->sampler().version();
        // The level-of-detail map casts its own rays: at most twice a second while refining.
        const bool lodDue = v.display == 3 && (shownDisplay != 3 || (version != shownVersion && secondsSince(lodTime) > 0.5));
        if (v.display == 3 ? !lodDue : version == shownVersion && v.display == shownDisplay) return;
        rgba.resize(std::size_t(w) * h * 4);
        auto put = [&](int x, int y, double r, double g, double b) {
            std::uint8_t* p = &rgba[(std::size_t(h - 1 - y) * w + x) * 4];  // image rows top down, GL rows bottom up
            p[0] = encode(r), p[1] = encode(g), p[2] = encode(b), p[3] = 255;
        };
        if (v.display == 0) {
            const auto& img = v.render->sampler().image();
            for (int y = 0; y < h; ++y)
                for (int x = 0; x < w; ++x) {
                    const glm::dvec4& c = img[std::size_t(y) * w + x];
                    put(x, y, c.r, c.g, c.b);
                }
        } else if (v.display == 3) {
            const std::vector<glm::vec3> map = lodMap(v.render->outOfCore(), v.scene, v.levels, v.verbose);
            for (int y = 0; y < h; ++y)
                for (int x = 0; x < w; ++x) {
                    const glm::vec3& c = map[std::size_t(y) * w + x];
                    put(x, y, c.r, c.g, c.b);
                }
            lodTime = Clock::now();
        } else {
            // Error density (log scale over six decades below its maximum) or the quadtree.
            Image img = v.display == 1 ? app::samplerImage(v.render->sampler()) : app::quadtreeOverlay(v.render->sampler());
            const auto& ed = img.channel("error_density");
            const float top = ed.empty() ? 1.0f : *std::max_element(ed.begin(), ed.end());
            for (int y = 0; y < h; ++y)
                for (int x = 0; x < w; ++x) {
                    const std::size_t q = std::size_t(y) * w + x;
                    if (v.display == 1) {
                        const double t = top > 0 && ed[q] > 0 ? std::clamp(1.0 + std::log10(double(ed[q]) / double(top)) / 6.0, 0.0, 1.0) : 0.0;
                        put(x, y, t, t * t, 0.2 * t);
                    } else {
                        put(x, y, img.channel("R")[q], img.channel("G")[q], img.channel("B")[q]);
                    }
                }
        }
        glTextureSubImage2D(target.tex, 0, 0, 0, w, h, GL_RGBA, GL_UNSIGNED_BYTE, rgba.data());
        shownVersion = version;
        shownDisplay = v.display;
    };
    int frames = 0;
    // One frame: the sampler's slice of time (what is left of the frame after the display's
    // measured cost, at least 5 ms or the whole frame target if less), then the display and the HUD. Returns true when an
    // iteration completed in it.
    auto frame = [&]() {
        const auto t0 = Clock::now();
        if (input_.width > 0 && input_.height > 0 && (input_.width != v.scene.width || input_.height != v.scene.height)) {
            // A new window size: the image follows it (a minimised window, 0 x 0, keeps the last).
            v.scene.width = std::min(input_.width, 16384);
            v.scene.height = std::min(input_.height, 16384);
            target.make(v.scene.width, v.scene.height);
            shownVersion = ~std::uint64_t(0);
            shownDisplay = -1;
            v.dirty = true;
            if (v.verbose) std::printf("resize: %dx%d\n", v.scene.width, v.scene.height);
        }
        const double slice = std::max(std::min(0.005, v.frameTarget), v.frameTarget - drawSeconds);
        const bool completed = v.work(t0 + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(slice)));
        const double workSeconds = secondsSince(t0);
        const auto t1 = Clock::now();
        upload();
        int fw = 0, fh = 0;
        glfwGetFramebufferSize(window.window(), &fw, &fh);
        glBlitNamedFramebuffer(target.fbo, 0, 0, 0, v.scene.width, v.scene.height, 0, 0, fw, fh, GL_COLOR_BUFFER_BIT, GL_LINEAR);
        hud();
        glfwSwapBuffers(window.window());
        gl::checkErrors("viewer frame");
        const double d = secondsSince(t1), f = secondsSince(t0);
        drawSeconds = frames ? 0.8 * drawSeconds + 0.2 * d : d;
        frameSeconds = frames ? 0.8 * frameSeconds + 0.2 * f : f;
        if (v.verbose && v.render->started()) {
            const auto [cast, total] = v.render->sampler().progress();
            std::printf("frame %d: %.1f ms (refinement %.1f ms, display %.1f ms); iteration %d, %zu of %zu rays cast%s\n", frames,
                        1e3 * f, 1e3 * workSeconds, 1e3 * d, v.render->sampler().iteration(), cast, total,
                        v.render->sampler().provisional() ? "; coarser levels stand in" : "");
        }
        ++frames;
        // The shot is what the window shows (written outside the frame's time); after a change
        // in this frame's HUD it waits a frame.
        if (!v.screenshotPending.empty() && !v.dirty) {
            v.screenshot(v.screenshotPending);
            v.screenshotPending.clear();
        }
        return completed;
    };

    if (!script.empty()) {
        playScript(v, script, window, frame);
        return 0;
    }

    // Interactive: frames back to back while refining, on events (or ten a second) when idle.
    while (!v.quit && !glfwWindowShouldClose(window.window()) && !interruptRequested().load()) {
        if (v.dirty || !v.render->done()) glfwPollEvents();
        else glfwWaitEventsTimeout(0.1);
        double x, y;
        glfwGetCursorPos(window.window(), &x, &y);
        const bool left = glfwGetMouseButton(window.window(), GLFW_MOUSE_BUTTON_LEFT) == GLFW_PRESS;
        const bool right = glfwGetMouseButton(window.window(), GLFW_MOUSE_BUTTON_RIGHT) == GLFW_PRESS;
        const bool ui = ImGui::GetIO().WantCaptureMouse;
        if (left && input_.left && !ui) v.orbit(-(x - input_.x) * 0.4, (y - input_.y) * 0.4);
        if (right && input_.right && !ui) v.pan((x - input_.x) / v.scene.height, (y - input_.y) / v.scene.height);
        input_.x = x, input_.y = y, input_.left = left, input_.right = right;
        frame();
    }
    return 0;
}

}  // namespace brickcast::tools
