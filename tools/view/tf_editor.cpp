// SPDX-License-Identifier: MIT
// The viewer's transfer-function editor panel.
#include "tools/view/tf_editor.h"

#include "tools/view/histogram.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "render/render_volume.h"

#include <imgui.h>

#include <cfloat>
#include <filesystem>
#include <optional>

namespace brickcast::tools {

namespace {

namespace fs = std::filesystem;

/// In core: the value range and histogram of the volume the renderer loaded.
void histogramFromRenderer(ViewState& v)
{
    const RenderVolume& rv = *v.render->inCoreVolume();
    v.valueMin = rv.sourceStats().min;
    v.valueMax = rv.sourceStats().max > v.valueMin ? rv.sourceStats().max : v.valueMin + 1;
    v.histogram = logHistogram(
        rv.volume().voxelCount(), [&](std::size_t i) { return rv.volume().value(i); }, v.valueMin,
        v.valueMax);
}

/// A value slider (between the neighbours), emission and absorption for each control point, and
/// its add and remove buttons; applies this frame's edit.
void pointEditors(ViewState& v)
{
    std::vector<TfPoint> pts = v.scene.transferFunction.points();
    bool edited = false;
    std::optional<std::size_t> add, remove;
    for (std::size_t i = 0; i < pts.size(); ++i) {
        ImGui::PushID(int(i));
        float value = float(pts[i].value), a = float(pts[i].absorption);
        float e[3] = {float(pts[i].emission[0]), float(pts[i].emission[1]),
                      float(pts[i].emission[2])};
        const float lo = float(i == 0 ? v.valueMin : pts[i - 1].value),
                    hi = float(i + 1 == pts.size() ? v.valueMax : pts[i + 1].value);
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
        if (add)
            v.addTfPoint(*add);
        else if (remove)
            v.removeTfPoint(*remove);
        else if (edited)
            v.setTransferFunction(TransferFunction(pts));
    } catch (const ValueError&) {
        // positions must stay strictly increasing: keep the last valid function
    }
}

/// Save the scene, or load its transfer function, at v.scenePath.
void sceneButtons(ViewState& v)
{
    if (ImGui::Button("save scene"))
        writeTextAtomically(v.scenePath, v.scene.toJson().dump(2) + "\n");
    ImGui::SameLine();
    if (ImGui::Button("load scene") && fs::is_regular_file(v.scenePath)) {
        Scene loaded = Scene::load(v.scenePath);
        v.setTransferFunction(loaded.transferFunction);
    }
    ImGui::SameLine();
    ImGui::TextUnformatted(v.scenePath.c_str());
}

}  // namespace

void drawTfEditor(ViewState& v)
{
    ImGui::SetNextWindowPos(ImVec2(8, 300), ImGuiCond_FirstUseEver);
    ImGui::SetNextWindowBgAlpha(0.75f);
    if (ImGui::Begin("transfer function")) {
        if (v.histogram.empty() && v.render->inCoreVolume()) histogramFromRenderer(v);
        ImGui::PlotHistogram("##histogram", v.histogram.data(), int(v.histogram.size()), 0,
                             "values (log count)", 0.0f, FLT_MAX, ImVec2(260, 60));
        pointEditors(v);
        sceneButtons(v);
    }
    ImGui::End();
}

}  // namespace brickcast::tools
