//! The reproduce study: table, report.json and figures (DESIGN §8).
