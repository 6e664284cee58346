//! Shared helpers of the closed-loop integration tests in `tests/tests/`.
