// SPDX-License-Identifier: MIT
// Opens a brick store and reads its first brick: what another program does with the library.
#include "store/brick_store.h"

#include <cstdio>

int main(int argc, char** argv)
{
    if (argc != 2) {
        std::fprintf(stderr, "usage: read_brick STORE\n");
        return 2;
    }
    try {
        const auto store = brickcast::BrickStore::open(argv[1]);
        const brickcast::BrickData b = store->read(store->records().at(0));
        double sum = 0;
        for (float v : b.values) sum += v;
        std::printf("levels %zu bricks %zu values %zu sum %.6g\n", store->info().levels.size(),
                    store->records().size(), b.values.size(), sum);
    } catch (const brickcast::Error& e) {
        std::fprintf(stderr, "read_brick: %s\n", e.what());
        return 1;
    }
    return 0;
}
