//! One way to log from the firmware: [`log_error!`](crate::log_error),
//! [`log_warn!`](crate::log_warn), [`log_info!`](crate::log_info),
//! [`log_debug!`](crate::log_debug), [`log_trace!`](crate::log_trace).
//!
//! With the `defmt` cargo feature each macro is the defmt macro of the same level (format
//! strings and arguments follow defmt's syntax, e.g. `"overrun {=u32} us", t`; arguments must
//! implement `defmt::Format`; the binary supplies the global logger). Without it (host builds,
//! tests) the macros evaluate their arguments by reference and emit nothing, so a variable used
//! only in a log line raises no warning and a release build carries no strings.

/// defmt, re-exported so the macros work wherever this crate's `defmt` feature is on.
#[cfg(feature = "defmt")]
#[doc(hidden)]
pub use defmt as __defmt;

/// Logs at error level (defmt with the `defmt` feature, nothing without).
#[macro_export]
macro_rules! log_error {
    ($($t:tt)*) => { $crate::__log_impl!(error, $($t)*) };
}

/// Logs at warning level (defmt with the `defmt` feature, nothing without).
#[macro_export]
macro_rules! log_warn {
    ($($t:tt)*) => { $crate::__log_impl!(warn, $($t)*) };
}

/// Logs at info level (defmt with the `defmt` feature, nothing without).
#[macro_export]
macro_rules! log_info {
    ($($t:tt)*) => { $crate::__log_impl!(info, $($t)*) };
}

/// Logs at debug level (defmt with the `defmt` feature, nothing without).
#[macro_export]
macro_rules! log_debug {
    ($($t:tt)*) => { $crate::__log_impl!(debug, $($t)*) };
}

/// Logs at trace level (defmt with the `defmt` feature, nothing without).
#[macro_export]
macro_rules! log_trace {
    ($($t:tt)*) => { $crate::__log_impl!(trace, $($t)*) };
}

/// Implementation detail of the `log_*` macros (defmt build).
#[cfg(feature = "defmt")]
#[doc(hidden)]
#[macro_export]
macro_rules! __log_impl {
    ($level:ident, $($t:tt)*) => { $crate::log::__defmt::$level!($($t)*) };
}

/// Implementation detail of the `log_*` macros (no-op build).
#[cfg(not(feature = "defmt"))]
#[doc(hidden)]
#[macro_export]
macro_rules! __log_impl {
    ($level:ident, $fmt:literal $(, $arg:expr)* $(,)?) => {{
        $( let _ = &$arg; )*
    }};
}

#[cfg(test)]
mod tests {
    #[test]
    fn macros_accept_defmt_style_arguments() {
        let overrun_us: u32 = 20_500;
        let jack = 3u8;
        crate::log_error!("scan overrun {=u32} us", overrun_us);
        crate::log_warn!("jack {=u8} skew", jack);
        crate::log_info!("mode change");
        crate::log_debug!("two {} {}", jack, overrun_us,);
        crate::log_trace!("x");
    }
}
