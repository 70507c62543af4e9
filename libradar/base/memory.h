#pragma once
// The process's peak memory, for the benchmark and the memory tests (a recording of any length
// must not grow it beyond its bound).
namespace radar {

// Peak resident memory [MB] since the last reset, where Linux tells it (/proc/self/clear_refs,
// VmHWM); 0 elsewhere.
void reset_peak_memory();
double peak_memory_mb();

}  // namespace radar
