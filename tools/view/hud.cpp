// SPDX-License-Identifier: MIT
// The viewer's Dear ImGui HUD: context, counters, sampler controls and help overlay.
#include "gl/gl.h"

#include "tools/view/hud.h"

#include "tools/view/tf_editor.h"
#include "tools/view/viewer_input.h"

#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>
#include <backends/imgui_impl_glfw.h>
#include <backends/imgui_impl_opengl3.h>
#include <imgui.h>

#include <filesystem>
#include <string>
#include <utility>

namespace brickcast::tools {

Hud::Hud(GLFWwindow* window, std::string glRenderer) : mGlRenderer(std::move(glRenderer))
{
    IMGUI_CHECKVERSION();
    ImGui::CreateContext();
    ImGui::GetIO().IniFilename = nullptr;
    ImGui_ImplGlfw_InitForOpenGL(window, true);
    ImGui_ImplOpenGL3_Init("#version 450");
}

Hud::~Hud()
{
    ImGui_ImplOpenGL3_Shutdown();
    ImGui_ImplGlfw_Shutdown();
    ImGui::DestroyContext();
}

void Hud::draw(ViewState& v, double frameSeconds, double drawSeconds) const
{
    ImGui_ImplOpenGL3_NewFrame();
    ImGui_ImplGlfw_NewFrame();
    ImGui::NewFrame();
    ImGui::SetNextWindowPos(ImVec2(8, 8), ImGuiCond_FirstUseEver);
    ImGui::SetNextWindowBgAlpha(0.75f);
    if (ImGui::Begin("brickcast")) {
        counters(v, frameSeconds, drawSeconds);
        ImGui::Separator();
        controls(v);
    }
    ImGui::End();
    drawTfEditor(v);
    if (v.showHelp) {
        ImGui::SetNextWindowPos(ImVec2(300, 8), ImGuiCond_FirstUseEver);
        ImGui::SetNextWindowBgAlpha(0.85f);
        if (ImGui::Begin("help (H)", &v.showHelp)) ImGui::TextUnformatted(kKeyHelp);
        ImGui::End();
    }
    ImGui::Render();
    ImGui_ImplOpenGL3_RenderDrawData(ImGui::GetDrawData());
}

void Hud::counters(const ViewState& v, double frameSeconds, double drawSeconds) const
{
    const AdaptiveSampler& smp = v.render->sampler();
    const IterationStats& st = smp.last();
    const auto [cast, total] = smp.progress();
    if (smp.done())
        ImGui::Text("iteration %d (%s)", st.iteration, st.stopReason.c_str());
    else
        ImGui::Text("iteration %d: %zu of %zu rays cast", smp.iteration(), cast, total);
    ImGui::Text("rays %llu  samples %llu", (unsigned long long)st.rays,
                (unsigned long long)st.samples);
    ImGui::Text("estimated eta_rel %.4g (screen %.2g, integrator %.2g, data %.2g)", st.etaRel,
                st.relative(st.etaScreen), st.relative(st.etaRay), st.relative(st.etaData));
    if (!st.message.empty()) ImGui::TextWrapped("%s", st.message.c_str());
    ImGui::Text("frame %.1f ms (%.0f/s), display %.1f ms", 1e3 * frameSeconds,
                frameSeconds > 0 ? 1 / frameSeconds : 0.0, 1e3 * drawSeconds);
    if (const BrickedRaycaster* br = v.render->outOfCore()) {
        const OutOfCoreStats& o = br->stats();
        ImGui::Text("bricks resident %zu / %d slots", br->pool().residentRecords().size(),
                    o.gpuSlots);
        ImGui::Text("requested %llu  loaded %llu  evicted %llu",
                    (unsigned long long)o.bricksRequested, (unsigned long long)o.bricksLoaded,
                    (unsigned long long)o.bricksEvicted);
        if (const app::StreamingPointEvaluator* se = v.render->streaming(); se && se->queuedBricks())
            ImGui::Text("streaming: %zu bricks queued%s", se->queuedBricks(),
                        smp.provisional() ? ", coarser levels shown" : "");
        ImGui::Text("budgets: GPU %zu MiB, host %zu MiB", v.budgets.gpuBudgetBytes >> 20,
                    v.budgets.hostBudgetBytes >> 20);
        if (!br->failedBricks().empty())
            ImGui::TextColored(ImVec4(1, 0.4f, 0.3f, 1), "%zu bricks failed to load",
                               br->failedBricks().size());
    }
    ImGui::Text("GL: %s", mGlRenderer.c_str());
}

void Hud::controls(ViewState& v)
{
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
    for (std::size_t i = 0; i < v.scene.meshes.size(); ++i) {
        // One toggle per mesh, named by its file.
        MeshSpec& m = v.scene.meshes[i];
        bool shown = m.visible;
        const std::string label = "mesh " + std::to_string(i) + ": " +
                                  std::filesystem::path(m.source).filename().string();
        if (ImGui::Checkbox(label.c_str(), &shown)) v.setMeshVisible(i, shown);
    }
    ImGui::RadioButton("image", &v.display, kDisplayImage);
    ImGui::SameLine();
    ImGui::RadioButton("error density", &v.display, kDisplayError);
    ImGui::RadioButton("quadtree", &v.display, kDisplayQuadtree);
    ImGui::SameLine();
    ImGui::RadioButton("level of detail", &v.display, kDisplayLod);
    if (v.display == kDisplayLod)
        ImGui::TextWrapped(
            "level 0 blue ... level %d yellow; hatched: a coarser level stands in; magenta: "
            "missing; "
            "black: no sample",
            v.levels - 1);
}

}  // namespace brickcast::tools
