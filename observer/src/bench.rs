//! Benchmarks behind `aerobat bench`.
