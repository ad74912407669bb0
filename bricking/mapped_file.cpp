// SPDX-License-Identifier: MIT
#include "bricking/mapped_file.h"

#include <signal.h>
#include <sys/mman.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <limits>
#include <mutex>
#include <vector>

namespace brickcast {

namespace {

/// The live mappings, as the SIGBUS handler sees them: it may only read lock-free atomics.
struct Slot {
    std::atomic<std::uintptr_t> begin{0}, end{0};  ///< begin 0: no mapping here
    std::atomic<std::uint64_t> lostPages{0};
};
static_assert(std::atomic<std::uintptr_t>::is_always_lock_free &&
                  std::atomic<std::uint64_t>::is_always_lock_free,
              "the SIGBUS handler reads the registry without locks");

/// One slot per mapped brick file. Linux allows 65530 mappings a process by default
/// (vm.max_map_count), so more slots would not map more files; a store keeps 256 bricks a file
/// by default, so this covers some 16 million bricks open at once before reads fall back to pread.
constexpr std::size_t kSlots = 65536;
std::array<Slot, kSlots> gSlots;
std::atomic<std::size_t> gSlotsInUse{0};  ///< slots at and above this were never taken
std::vector<std::size_t> gFreeSlots;      ///< taken once, free again (under gSlotsMutex)
std::mutex gSlotsMutex;
std::uintptr_t gPageSize = 4096;
struct sigaction gPrevious {};

void onSigbus(int sig, siginfo_t* info, void* context)
{
    const int savedErrno = errno;
    const auto addr = reinterpret_cast<std::uintptr_t>(info ? info->si_addr : nullptr);
    const std::size_t slots = gSlotsInUse.load(std::memory_order_acquire);
    for (std::size_t i = 0; i < slots; ++i) {
        Slot& s = gSlots[i];
        const std::uintptr_t b = s.begin.load(std::memory_order_acquire);
        if (b == 0 || addr < b || addr >= s.end.load(std::memory_order_acquire)) continue;
        // Counted before the zero page appears, so that no reader sees zeros and an unchanged
        // count.
        s.lostPages.fetch_add(1, std::memory_order_seq_cst);
        void* page = reinterpret_cast<void*>(addr & ~(gPageSize - 1));
        if (::mmap(page, gPageSize, PROT_READ, MAP_PRIVATE | MAP_ANONYMOUS | MAP_FIXED, -1, 0) !=
            MAP_FAILED) {
            errno = savedErrno;
            return;  // the access is retried and reads zeros
        }
        break;
    }
    // Not a brick file's page (or no zero page could be mapped): what would have happened
    // without this handler.
    if (gPrevious.sa_flags & SA_SIGINFO) {
        if (gPrevious.sa_sigaction) {
            gPrevious.sa_sigaction(sig, info, context);
            errno = savedErrno;
            return;
        }
    } else if (gPrevious.sa_handler != SIG_DFL && gPrevious.sa_handler != SIG_IGN) {
        gPrevious.sa_handler(sig);
        errno = savedErrno;
        return;
    }
    struct sigaction fallback {};
    fallback.sa_handler = SIG_DFL;
    sigemptyset(&fallback.sa_mask);
    ::sigaction(SIGBUS, &fallback, nullptr);
    ::raise(sig);  // delivered on return: the default action, the process ends
}

void installHandler()
{
    static std::once_flag once;
    std::call_once(once, [] {
        const long page = ::sysconf(_SC_PAGESIZE);
        if (page > 0) gPageSize = std::uintptr_t(page);
        ::sigaction(SIGBUS, nullptr, &gPrevious);  // before ours can run and read it
        struct sigaction action {};
        action.sa_sigaction = onSigbus;
        action.sa_flags = SA_SIGINFO;
        sigemptyset(&action.sa_mask);
        ::sigaction(SIGBUS, &action, nullptr);
    });
}

}  // namespace

std::unique_ptr<MappedFile> MappedFile::map(int fd, std::uint64_t size)
{
    if (size == 0 || size > std::numeric_limits<std::size_t>::max() / 2) return nullptr;
    installHandler();
    std::lock_guard<std::mutex> lock(gSlotsMutex);
    std::size_t slot = gSlotsInUse.load();
    if (!gFreeSlots.empty())
        slot = gFreeSlots.back();
    else if (slot == kSlots)
        return nullptr;
    void* p = ::mmap(nullptr, std::size_t(size), PROT_READ, MAP_SHARED, fd, 0);
    if (p == MAP_FAILED) return nullptr;
    if (!gFreeSlots.empty())
        gFreeSlots.pop_back();
    else
        gSlotsInUse.store(slot + 1, std::memory_order_release);
    std::unique_ptr<MappedFile> m(new MappedFile);
    m->mData = static_cast<const std::uint8_t*>(p);
    m->mSize = size;
    m->mSlot = slot;
    Slot& s = gSlots[slot];
    s.lostPages.store(0);
    s.end.store(reinterpret_cast<std::uintptr_t>(p) + std::size_t(size), std::memory_order_release);
    s.begin.store(reinterpret_cast<std::uintptr_t>(p), std::memory_order_release);
    m->mLostPages = &s.lostPages;
    return m;
}

MappedFile::~MappedFile()
{
    std::lock_guard<std::mutex> lock(gSlotsMutex);
    Slot& s = gSlots[mSlot];
    s.begin.store(0, std::memory_order_release);
    ::munmap(const_cast<std::uint8_t*>(mData), std::size_t(mSize));
    gFreeSlots.push_back(mSlot);
}

}  // namespace brickcast
