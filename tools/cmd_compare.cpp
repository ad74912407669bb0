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
                 "pixels (the paper's error), max abs difference and PSNR. An adaptive render's EXR also carries its "
                 "own error estimate (error_total): then also where the true error exceeds it.",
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
    const ImageError e = imageError(a, b);
    const double etaRel = e.etaRel, maxAbs = e.maxAbs, psnr = e.psnrDb;
    const bool estimated = a.hasChannel("error_total");
    EstimateCheck c;
    if (estimated) c = checkEstimate(a, b);
    if (json) {
        nlohmann::json j = {{"eta_rel", etaRel}, {"max_abs", maxAbs}, {"psnr_db", psnr}, {"pixels", a.pixelCount()}};
        j["estimate"] = estimated ? nlohmann::json{{"eta_rel", c.etaEstimated},
                                                   {"effectivity", c.effectivity},
                                                   {"pixels_exceeded", c.exceeded},
                                                   {"eta_rel_exceeded", c.exceededTrue}}
                                  : nlohmann::json(nullptr);
        std::printf("%s\n", j.dump(2).c_str());
    } else {
        std::printf("eta_rel %.4g, max abs %.4g, PSNR %.2f dB over %zu pixels\n", etaRel, maxAbs, psnr, a.pixelCount());
        if (estimated)
            std::printf("estimated eta_rel %.4g (effectivity %.3g); the true error exceeds the estimate in %zu pixels "
                        "(%.2f %%), which hold eta_rel %.4g of it\n",
                        c.etaEstimated, c.effectivity, c.exceeded, 100.0 * double(c.exceeded) / double(a.pixelCount()),
                        c.exceededTrue);
    }
    return 0;
}

}  // namespace brickcast::tools
