//! SVG figures of the report (DESIGN §8).
