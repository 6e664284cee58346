//! Assembly-level tests.
