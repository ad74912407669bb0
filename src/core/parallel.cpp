// SPDX-License-Identifier: MIT
#include "core/parallel.h"

#include <tbb/parallel_for.h>

#if defined(__SANITIZE_THREAD__)
#include <tbb/global_control.h>

#include <algorithm>
#include <atomic>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>
#endif

namespace brickcast {

#if defined(__SANITIZE_THREAD__)
namespace {
// Debian's TBB is not built with ThreadSanitizer: its library hands tasks to its workers through
// synchronisation TSan cannot see, while its templates, compiled into our code and OpenVDB's
// headers, are instrumented, so every TBB loop reads as a race. Under TSan, TBB gets no worker
// threads (OpenVDB's own loops run on the thread that calls them), and parallelFor runs on plain
// threads, which TSan sees whole: what it checks is our bodies and the data they share.
const tbb::global_control kTbbOnTheCallingThread(tbb::global_control::max_allowed_parallelism, 1);
}  // namespace

void parallelFor(std::size_t begin, std::size_t end, const std::function<void(std::size_t)>& body)
{
    if (begin >= end) return;
    // At least two threads, so bodies run concurrently even on one core.
    const std::size_t threads = std::min<std::size_t>(std::max(2u, std::thread::hardware_concurrency()), end - begin);
    std::atomic<std::size_t> next{begin};
    std::mutex failed;
    std::exception_ptr error;
    auto work = [&] {
        for (std::size_t i = next++; i < end; i = next++) {
            try {
                body(i);
            } catch (...) {
                std::lock_guard<std::mutex> lock(failed);
                if (!error) error = std::current_exception();
                next = end;
            }
        }
    };
    std::vector<std::thread> pool;
    for (std::size_t t = 1; t < threads; ++t) pool.emplace_back(work);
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
