// SPDX-License-Identifier: MIT
#include "tools/cli_common.h"
#include "tools/commands.h"

#include "core/error.h"
#include "image/image_io.h"

#include <cmath>
#include <cstdio>

namespace brickcast::tools {

int runCompare(const std::vector<std::string>& args)
{
    CLI::App app{"Compare an image against a reference: eta_rel = ||u - u_ref|| / ||u_ref|| over the RGB of all "
                 "pixels (the paper's error), max abs difference and PSNR.",
                 "brickcast compare"};
    std::string image, reference;
    bool json = false;
    app.add_option("image", image, "EXR to measure")->required();
    app.add_option("reference", reference, "reference EXR of the same size")->required();
    app.add_flag("--json", json, "print a JSON summary");
    if (int rc = parseArgs(app, args); rc >= 0) return rc;
    Image a = readExr(image), b = readExr(reference);
    if (a.width() != b.width() || a.height() != b.height())
        throw FormatError(image + ": is " + std::to_string(a.width()) + "x" + std::to_string(a.height()) + ", the reference " +
                          reference + " is " + std::to_string(b.width()) + "x" + std::to_string(b.height()));
    double err2 = 0, ref2 = 0, maxAbs = 0;
    for (const char* c : {"R", "G", "B"}) {
        if (!a.hasChannel(c) || !b.hasChannel(c)) throw FormatError(std::string("both images need channel ") + c);
        const auto& x = a.channel(c);
        const auto& y = b.channel(c);
        for (std::size_t i = 0; i < x.size(); ++i) {
            double d = double(x[i]) - double(y[i]);
            err2 += d * d;
            ref2 += double(y[i]) * double(y[i]);
            maxAbs = std::max(maxAbs, std::fabs(d));
        }
    }
    double etaRel = ref2 > 0 ? std::sqrt(err2 / ref2) : (err2 > 0 ? 1.0 : 0.0);
    double mse = err2 / (3.0 * double(a.pixelCount()));
    double psnr = mse > 0 ? 10 * std::log10(1.0 / mse) : 999.0;
    if (json) {
        nlohmann::json j = {{"eta_rel", etaRel}, {"max_abs", maxAbs}, {"psnr_db", psnr}, {"pixels", a.pixelCount()}};
        std::printf("%s\n", j.dump(2).c_str());
    } else {
        std::printf("eta_rel %.4g, max abs %.4g, PSNR %.2f dB over %zu pixels\n", etaRel, maxAbs, psnr, a.pixelCount());
    }
    return 0;
}

}  // namespace brickcast::tools
