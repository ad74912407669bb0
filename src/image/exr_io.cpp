// SPDX-License-Identifier: MIT
#include "image/image_io.h"

#include "core/atomic_file.h"
#include "core/error.h"

#include <ImfChannelList.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfInputFile.h>
#include <ImfOutputFile.h>
#include <ImfStdIO.h>
#include <ImfStringAttribute.h>
#include <ImathBox.h>

#include <sys/stat.h>

namespace brickcast {

void writeExr(const Image& image, const std::string& path)
{
    writeAtomically(path, [&](const std::string& tmp) {
        try {
            Imf::Header header(image.width(), image.height());
            header.compression() = Imf::ZIP_COMPRESSION;
            for (const auto& [k, v] : image.attributes()) header.insert(k, Imf::StringAttribute(v));
            Imf::FrameBuffer fb;
            for (const auto& name : image.channelNames()) {
                header.channels().insert(name, Imf::Channel(Imf::FLOAT));
                const auto& data = image.channel(name);
                fb.insert(name, Imf::Slice(Imf::FLOAT, (char*)data.data(), sizeof(float),
                                           sizeof(float) * std::size_t(image.width())));
            }
            // OpenEXR seeks back to write the table of line offsets, which a pipe, FIFO or device
            // cannot: there, the file is made in memory and then written out in order.
            struct stat st {};
            if (::stat(tmp.c_str(), &st) == 0 && !S_ISREG(st.st_mode)) {
                Imf::StdOSStream memory;
                {
                    Imf::OutputFile file(memory, header);
                    file.setFrameBuffer(fb);
                    file.writePixels(image.height());
                }
                writeBytes(tmp, memory.str(), path + ": cannot write EXR",
                           " (the output takes no more bytes)");
                return;
            }
            Imf::OutputFile file(tmp.c_str(), header);
            file.setFrameBuffer(fb);
            file.writePixels(image.height());
        } catch (const Error&) {
            throw;
        } catch (const std::exception& e) {
            throw IoError(path + ": cannot write EXR (" + e.what() + ")");
        }
    });
}

Image readExr(const std::string& path)
{
    try {
        Imf::InputFile file(path.c_str());
        Imath::Box2i dw = file.header().dataWindow();
        int w = dw.max.x - dw.min.x + 1, h = dw.max.y - dw.min.y + 1;
        Image img(w, h);
        Imf::FrameBuffer fb;
        for (auto it = file.header().channels().begin(); it != file.header().channels().end();
             ++it) {
            auto& data = img.channel(it.name());
            char* base = (char*)(data.data() - dw.min.x - std::ptrdiff_t(dw.min.y) * w);
            fb.insert(it.name(),
                      Imf::Slice(Imf::FLOAT, base, sizeof(float), sizeof(float) * std::size_t(w)));
        }
        for (auto it = file.header().begin(); it != file.header().end(); ++it)
            if (auto* s = dynamic_cast<const Imf::StringAttribute*>(&it.attribute()))
                img.attributes()[it.name()] = s->value();
        file.setFrameBuffer(fb);
        file.readPixels(dw.min.y, dw.max.y);
        return img;
    } catch (const Error&) {
        throw;
    } catch (const std::exception& e) {
        throw FormatError(path + ": cannot read EXR (" + e.what() + ")");
    }
}

}  // namespace brickcast
