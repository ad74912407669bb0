// SPDX-License-Identifier: MIT
#include "core/parallel.h"

#include <tbb/parallel_for.h>

#if defined(__SANITIZE_THREAD__)
#define BRICKCAST_TSAN 1
#elif defined(__has_feature)
#if __has_feature(thread_sanitizer)
#define BRICKCAST_TSAN 1
#endif
#endif

#if defined(BRICKCAST_TSAN)
#include <tbb/global_control.h>

#include <algorithm>
#include <atomic>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>
#endif

namespace brickcast {

#if defined(BRICKCAST_TSAN)
namespace {
// Debian's TBB is not built with ThreadSanitizer: its library hands tasks to its workers through
// synchronisation TSan cannot see, while its templates, compiled into our code and OpenVDB's
// headers, are instrumented, so every TBB loop reads as a race. Under TSan, TBB gets no worker
// threads (OpenVDB's own loops run on the thread that calls them), and parallelFor runs on plain
// threads, which TSan sees whole: what it checks is our bodies and the data they share.
const tbb::global_control kTbbOnTheCallingThread(tbb::global_control::max_allowed_parallelism, 1);
}  // namespace

// TSan builds link every executable with -Wl,--undefined= this symbol (CMakeLists.txt), so this
// file, and the control above, are in each of them whether or not it calls parallelFor.
extern "C" const int brickcast_tsan_tbb_serial = 1;

void parallelFor(std::size_t begin, std::size_t end, const std::function<void(std::size_t)>& body)
{
    if (begin >= end) return;
    // At least two threads, so bodies run concurrently even on one core.
    const std::size_t threads = std::min<std::size_t>(std::max(2u, std::thread::hardware_concurrency()), end - begin);
    std::atomic<std::size_t> next{begin};
    std::mutex failed;
    std::exception_ptr error;
    auto fail = [&](std::exception_ptr e) {
        std::lock_guard<std::mutex> lock(failed);
        if (!error) error = e;
        next = end;
    };
    auto work = [&] {
        for (std::size_t i = next++; i < end; i = next++) {
            try {
                body(i);
            } catch (...) {
                fail(std::current_exception());
            }
        }
    };
    std::vector<std::thread> pool;
    try {
        for (std::size_t t = 1; t < threads; ++t) pool.emplace_back(work);
    } catch (...) {
        fail(std::current_exception());  // a thread that cannot start: the others finish, then throw
    }
    work();
    for (std::thread& t : pool) t.join();
    if (error) std::rethrow_exception(error);
}
#else
void parallelFor(std::size_t begin, std::size_t end, const std::function<void(std::size_t)>& body)
{
    if (begin >= end) return;
    tbb::parallel_for(begin, end, [&](std::size_t i) { body(i); });
}
#endif

}  // namespace brickcast
