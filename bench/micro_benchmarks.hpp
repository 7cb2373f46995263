#pragma once
/// @file
/// The in-process benchmarks of cdcr-bench (Google Benchmark): each hot path's cost per call, and
/// its heap allocations per call (counter "allocs", counted by interposing malloc on the timed
/// thread, so Eigen's and operator new's alike are seen in a Release build).

namespace cdcr::bench {

/// Registers every micro-benchmark with Google Benchmark. Benchmark names:
///   controller_update/<algorithm>, rbf_forward_adapt, plant_step/<disks>, plant_control_period,
///   ekf_step, serialize/<Type>.
void register_micro_benchmarks();

}  // namespace cdcr::bench
