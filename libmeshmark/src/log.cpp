// The library's diagnostics: every message goes to the caller's callback
// (meshmark::set_log_callback, meshmark_set_log_callback), never to a stream.
#include <atomic>
#include <cstdarg>
#include <cstdio>
#include <memory>
#include <mutex>

#include "internal.hpp"

namespace meshmark {
namespace detail {
namespace {

std::mutex g_log_mutex;
std::shared_ptr<const LogCallback> g_log_callback;  // guarded by g_log_mutex
std::atomic<bool> g_log_on{false};

}  // namespace

bool log_enabled() { return g_log_on.load(std::memory_order_relaxed); }

void log_message(const char* format, ...) {
    if (!log_enabled()) return;
    std::shared_ptr<const LogCallback> callback;
    {
        std::lock_guard<std::mutex> lock(g_log_mutex);
        callback = g_log_callback;
    }
    if (!callback) return;
    va_list args, copy;
    va_start(args, format);
    va_copy(copy, args);
    const int n = std::vsnprintf(nullptr, 0, format, copy);
    va_end(copy);
    std::string text(n > 0 ? static_cast<std::size_t>(n) : 0, '\0');
    if (n > 0) std::vsnprintf(&text[0], text.size() + 1, format, args);
    va_end(args);
    while (!text.empty() && text.back() == '\n') text.pop_back();
    (*callback)(text);
}

}  // namespace detail

LogCallback set_log_callback(LogCallback callback) {
    std::shared_ptr<const LogCallback> next = callback ? std::make_shared<const LogCallback>(std::move(callback)) : nullptr;
    std::shared_ptr<const LogCallback> previous;
    {
        std::lock_guard<std::mutex> lock(detail::g_log_mutex);
        previous = std::move(detail::g_log_callback);
        detail::g_log_callback = std::move(next);
        detail::g_log_on.store(detail::g_log_callback != nullptr, std::memory_order_relaxed);
    }
    return previous ? *previous : LogCallback();
}

}  // namespace meshmark
