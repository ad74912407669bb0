// SPDX-License-Identifier: MIT
#include "render/render_settings.h"

#include "core/error.h"

#include <cmath>
#include <tuple>

namespace brickcast {

namespace {
void requireRange(double v, double lo, double hi, const std::string& what)
{
    if (!(v >= lo && v <= hi) || !std::isfinite(v))
        throw ValueError(what + " must be in [" + std::to_string(lo) + ", " + std::to_string(hi) +
                         "], got " + std::to_string(v));
}
}  // namespace

void IntegratorSettings::validate() const
{
    requireRange(step, 1e-6, 10, "integrator step");
    requireRange(termination, 0, 1, "integrator termination");
    if (maxSteps < 1) throw ValueError("integrator max_steps must be at least 1");
    if (kind == IntegratorKind::StepDoubling) {
        requireRange(tolerance, 0, 1e3, "integrator tolerance");
        requireRange(hMin, 1e-6, 10, "integrator h_min");
        requireRange(hMax, hMin, 10, "integrator h_max (at least h_min)");
        if (hMax / hMin > double(1 << 24))
            throw ValueError("integrator h_max / h_min must be at most 2^24");
    }
}

const std::vector<EffectInfo>& effectTable()
{
    static const std::vector<EffectInfo> table = {
        {"shading", "BC_EFFECT_SHADING", &Effects::shading},
        {"iso-surface", "BC_EFFECT_ISO_SURFACE", &Effects::isoSurface},
        {"meshes", "BC_EFFECT_MESHES", &Effects::meshes},
    };
    return table;
}

Effects parseEffects(const std::vector<std::string>& names)
{
    Effects e;
    for (const auto& n : names) {
        bool found = n == "emission-absorption";  // always on; naming it is allowed
        for (const auto& info : effectTable())
            if (n == info.name) {
                e.*info.flag = true;
                found = true;
            }
        if (!found) {
            std::string list = "emission-absorption";
            for (const auto& info : effectTable()) list += std::string(", ") + info.name;
            throw ValueError("unknown effect '" + n + "' (expected one of: " + list + ")");
        }
    }
    return e;
}

std::vector<std::string> effectNames(const Effects& e)
{
    std::vector<std::string> out{"emission-absorption"};
    for (const auto& info : effectTable())
        if (e.*info.flag) out.push_back(info.name);
    return out;
}

void ShadingSettings::validate() const
{
    requireRange(ambient, 0, 10, "shading ambient");
    requireRange(diffuse, 0, 10, "shading diffuse");
    requireRange(specular, 0, 10, "shading specular");
    requireRange(shininess, 1, 1024, "shading shininess");
    requireRange(gradientReference, 0, 1e30, "shading gradient_reference");
}

double ShadingSettings::resolvedGradientReference(const TransferFunction& tf) const
{
    if (gradientReference > 0) return gradientReference;
    const auto& p = tf.points();
    double span = p.empty() ? 0.0 : p.back().value - p.front().value;
    return span > 0 ? 0.01 * span : 1e-6;
}

void IsoSettings::validate() const
{
    if (!std::isfinite(value)) throw ValueError("iso-surface value must be finite");
    for (double c : color) requireRange(c, 0, 1e6, "iso-surface color");
    if (refineSteps < 0 || refineSteps > 40)
        throw ValueError("iso-surface refine_steps must be in [0, 40]");
}

void RenderSettings::validate() const
{
    integrator.validate();
    shading.validate();
    iso.validate();
    for (double c : background) requireRange(c, 0, 1e6, "background");
}

Filter parseFilter(const std::string& name)
{
    for (Filter f : {Filter::Auto, Filter::Texture, Filter::Exact})
        if (name == filterName(f)) return f;
    throw ValueError("expected auto, texture or exact, got '" + name + "'");
}

const char* filterName(Filter f)
{
    return f == Filter::Auto ? "auto" : f == Filter::Texture ? "texture" : "exact";
}

bool RenderSettings::operator==(const RenderSettings& o) const
{
    const IntegratorSettings& a = integrator;
    const IntegratorSettings& b = o.integrator;
    const bool doubling = a.kind == IntegratorKind::StepDoubling;
    return std::tie(a.kind, a.step, a.termination, a.maxSteps) == std::tie(b.kind, b.step, b.termination, b.maxSteps) &&
           (!doubling || std::tie(a.tolerance, a.hMin, a.hMax) == std::tie(b.tolerance, b.hMin, b.hMax)) &&
           effects == o.effects &&
           std::tie(shading.ambient, shading.diffuse, shading.specular, shading.shininess,
                    shading.gradientReference) == std::tie(o.shading.ambient, o.shading.diffuse, o.shading.specular,
                                                           o.shading.shininess, o.shading.gradientReference) &&
           std::tie(iso.value, iso.color, iso.refineSteps) == std::tie(o.iso.value, o.iso.color, o.iso.refineSteps) &&
           background == o.background && filter == o.filter && estimates == o.estimates &&
           strictDataBound == o.strictDataBound;
}

}  // namespace brickcast
