//! CPU time of the calling thread, for real-time factors that do not depend on how busy the
//! machine is.
//!
//! Linux exposes it in `/proc/thread-self/schedstat` (first field: nanoseconds on a CPU; the
//! kernel brings it up to date at scheduler ticks, so it is good to a few milliseconds);
//! elsewhere the figure is `None` and reports fall back to wall-clock time.

/// Seconds the calling thread has run on a CPU, if the platform says.
pub fn thread_cpu_s() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: u64 = text.split_whitespace().next()?.parse().ok()?;
    Some(ns as f64 * 1e-9)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cpu_time_advances_with_work() {
        let Some(a) = thread_cpu_s() else { return };
        // Busy for 100 ms of wall time: some of it on a CPU however loaded the machine is.
        let start = std::time::Instant::now();
        let mut x = 0u64;
        while start.elapsed() < std::time::Duration::from_millis(100) {
            for i in 0..10_000u64 {
                x = x.wrapping_mul(6364136223846793005).wrapping_add(i);
            }
        }
        std::hint::black_box(x);
        let b = thread_cpu_s().unwrap();
        assert!(b > a, "{a} -> {b}");
        assert!(
            b - a <= start.elapsed().as_secs_f64() + 0.01,
            "CPU time beyond wall time"
        );
    }
}
