//! CPU time of the calling thread, for real-time factors that do not depend on how busy the
//! machine is.
//!
//! Linux exposes it in `/proc/thread-self/schedstat` (first field: nanoseconds on a CPU);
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
        let mut x = 0u64;
        for i in 0..5_000_000u64 {
            x = x.wrapping_mul(6364136223846793005).wrapping_add(i);
        }
        std::hint::black_box(x);
        let b = thread_cpu_s().unwrap();
        assert!(b > a, "{a} -> {b}");
    }
}
