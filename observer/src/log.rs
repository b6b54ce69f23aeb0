//! CSV logs: validated reader and atomic writer (observer/doc/DESIGN.md §6).
//!
//! A log is a CSV file with one header row and one row per sample. Columns are found by name:
//! their order is free and extra columns are ignored, so a real rig's log runs through every
//! command unchanged. Values are stored column-major as `f64`.
//!
//! Conventions enforced here (the reader rejects anything else, naming file, line and column):
//! - the header is line 1; names are trimmed, must be non-empty and unique;
//! - every row has exactly as many fields as the header, and the file ends with a line ending
//!   (so a file truncated anywhere in its last line fails, naming that line);
//! - every value parsed is a finite number (no NaN, no ±inf);
//! - if a `t` column is present, it is strictly increasing;
//! - the file holds at least one data row.
//!
//! The writer formats every value with Rust's shortest round-trip formatting, so
//! `read(write(log))` reproduces every value bit for bit, and writes atomically
//! (temp file in the same directory, then rename).

use std::collections::HashMap;
use std::fmt;
use std::path::Path;

/// Name of the time column (s).
pub const TIME: &str = "t";

/// Condition columns present in every rig log: time (s), flapping frequency (Hz),
/// wind speed (m/s, air moving along −e1 of the world) and pitch (degrees).
pub const CONDITION_COLUMNS: [&str; 4] = ["t", "freq_hz", "wind_mps", "pitch_deg"];

/// Floating-base columns: R_B row-major (`r00 … r22`), p_B (world, m), ω_B (body frame, rad/s),
/// ṗ_B (world frame, m/s).
pub const BASE_COLUMNS: [&str; 18] = [
    "r00", "r01", "r02", "r10", "r11", "r12", "r20", "r21", "r22", "px", "py", "pz", "wx", "wy",
    "wz", "vx", "vy", "vz",
];

/// Load-cell wrench the robot exerts on the sensor, body frame, about the body-frame origin
/// (N, N·m).
pub const LOAD_CELL_COLUMNS: [&str; 6] = ["lc_fx", "lc_fy", "lc_fz", "lc_tx", "lc_ty", "lc_tz"];

/// Synthetic truth, when known: total aerodynamic force (world frame, N) and aerodynamic torque
/// about the body origin (body frame, N·m).
pub const TRUTH_COLUMNS: [&str; 6] = [
    "aero_fx", "aero_fy", "aero_fz", "aero_tx", "aero_ty", "aero_tz",
];

/// Column name of joint angle `coordinate` (rad).
pub fn q_column(coordinate: &str) -> String {
    format!("q_{coordinate}")
}

/// Column name of joint velocity `coordinate` (rad/s).
pub fn qd_column(coordinate: &str) -> String {
    format!("qd_{coordinate}")
}

/// Column name of the motor torque on `coordinate` (N·m).
pub fn tau_column(coordinate: &str) -> String {
    format!("tau_{coordinate}")
}

/// Required columns of a rig log for a model (observer/doc/DESIGN.md §6), in a canonical order:
/// the condition columns; for a floating base `r00 … r22`, `px py pz`, `wx wy wz`, `vx vy vz`;
/// then `q_NAME` for every coordinate, `qd_NAME` for every coordinate, `tau_NAME` for every
/// coordinate (model order); and with `load_cell` the six `lc_*` columns.
pub fn required_columns(coordinates: &[&str], floating: bool, load_cell: bool) -> Vec<String> {
    let mut out: Vec<String> = CONDITION_COLUMNS.iter().map(|s| s.to_string()).collect();
    if floating {
        out.extend(BASE_COLUMNS.iter().map(|s| s.to_string()));
    }
    out.extend(coordinates.iter().map(|c| q_column(c)));
    out.extend(coordinates.iter().map(|c| qd_column(c)));
    out.extend(coordinates.iter().map(|c| tau_column(c)));
    if load_cell {
        out.extend(LOAD_CELL_COLUMNS.iter().map(|s| s.to_string()));
    }
    out
}

/// A rejected log (or a rejected row pushed into a [`Log`]).
#[derive(Clone, Debug, PartialEq)]
pub struct LogError {
    /// File the log came from (`<memory>` for logs built in memory).
    pub file: String,
    /// 1-based line of the file (the header is line 1), when the problem has one.
    pub line: Option<usize>,
    /// The offending column, when the problem has one.
    pub column: Option<String>,
    /// What is wrong.
    pub message: String,
}

impl LogError {
    fn new(file: &str, line: Option<usize>, column: Option<&str>, message: String) -> Self {
        LogError {
            file: file.to_string(),
            line,
            column: column.map(|c| c.to_string()),
            message,
        }
    }
}

impl fmt::Display for LogError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file)?;
        if let Some(line) = self.line {
            write!(f, ":{line}")?;
        }
        if let Some(column) = &self.column {
            write!(f, ": column '{column}'")?;
        }
        write!(f, ": {}", self.message)
    }
}

impl std::error::Error for LogError {}

const MEMORY: &str = "<memory>";

/// A log: named columns of `f64` samples, stored column-major.
///
/// Invariants (kept by every constructor and by [`Log::push_row`]): names are unique and
/// non-empty, all columns have the same length, every value is finite, and a `t` column, if
/// present, is strictly increasing. So any `Log` can be written and read back unchanged.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Log {
    columns: Vec<String>,
    index: HashMap<String, usize>,
    data: Vec<Vec<f64>>,
    len: usize,
    ignored: Vec<LogError>,
}

impl Log {
    /// An empty log with these columns.
    ///
    /// # Panics
    /// If a name is empty or repeated: column names come from code, not from user input
    /// (use [`Log::try_new`] for names from outside).
    pub fn new(columns: Vec<String>) -> Self {
        match Self::try_new(columns) {
            Ok(log) => log,
            Err(e) => panic!("Log::new: {e}"),
        }
    }

    /// An empty log with these columns; rejects empty, repeated or CSV-unsafe names.
    pub fn try_new(columns: Vec<String>) -> Result<Self, LogError> {
        let mut index = HashMap::with_capacity(columns.len());
        for (i, name) in columns.iter().enumerate() {
            check_name(name, MEMORY, None)?;
            if index.insert(name.clone(), i).is_some() {
                return Err(LogError::new(
                    MEMORY,
                    None,
                    Some(name),
                    "duplicate column name".into(),
                ));
            }
        }
        let data = vec![Vec::new(); columns.len()];
        Ok(Log {
            columns,
            index,
            data,
            len: 0,
            ignored: Vec::new(),
        })
    }

    /// A log from whole columns (all of the same length, all values finite, `t` increasing).
    pub fn from_columns(columns: Vec<(String, Vec<f64>)>) -> Result<Self, LogError> {
        let (names, data): (Vec<String>, Vec<Vec<f64>>) = columns.into_iter().unzip();
        let mut log = Self::try_new(names)?;
        for (name, col) in log.columns.iter().zip(&data) {
            check_column(name, col, MEMORY)?;
        }
        if let Some(first) = data.first() {
            log.len = first.len();
            if let Some((name, col)) = log
                .columns
                .iter()
                .zip(&data)
                .find(|(_, c)| c.len() != log.len)
            {
                return Err(LogError::new(
                    MEMORY,
                    None,
                    Some(name),
                    format!("has {} values, expected {}", col.len(), log.len),
                ));
            }
        }
        log.data = data;
        Ok(log)
    }

    /// Adds a whole column to the log (its length must equal [`Log::len`], or the log must
    /// have no columns yet).
    pub fn add_column(&mut self, name: &str, values: Vec<f64>) -> Result<(), LogError> {
        check_name(name, MEMORY, None)?;
        if self.index.contains_key(name) {
            return Err(LogError::new(
                MEMORY,
                None,
                Some(name),
                "duplicate column name".into(),
            ));
        }
        let len = if self.columns.is_empty() {
            values.len()
        } else {
            self.len
        };
        check_values(name, &values, len)?;
        self.len = values.len();
        self.index.insert(name.to_string(), self.columns.len());
        self.columns.push(name.to_string());
        self.data.push(values);
        Ok(())
    }

    /// Replaces the values of an existing column (same length, finite, `t` increasing). The log
    /// is unchanged on error.
    pub fn set_column(&mut self, name: &str, values: Vec<f64>) -> Result<(), LogError> {
        let i = *self.index.get(name).ok_or_else(|| {
            LogError::new(MEMORY, None, Some(name), "no such column to replace".into())
        })?;
        check_values(name, &values, self.len)?;
        self.data[i] = values;
        Ok(())
    }

    /// Appends one sample. `row` holds one value per column, in the order of
    /// [`Log::columns`]. Rejects a wrong length, a non-finite value, or a `t` that does not
    /// increase; the log is unchanged on error.
    pub fn push_row(&mut self, row: &[f64]) -> Result<(), LogError> {
        if row.len() != self.columns.len() {
            return Err(LogError::new(
                MEMORY,
                None,
                None,
                format!(
                    "row has {} values, the log has {} columns",
                    row.len(),
                    self.columns.len()
                ),
            ));
        }
        for (i, &x) in row.iter().enumerate() {
            if !x.is_finite() {
                return Err(LogError::new(
                    MEMORY,
                    None,
                    Some(&self.columns[i]),
                    format!("value {x} at row {} is not finite", self.len),
                ));
            }
        }
        if let Some(&ti) = self.index.get(TIME)
            && let Some(&prev) = self.data[ti].last()
            && row[ti] <= prev
        {
            return Err(LogError::new(
                MEMORY,
                None,
                Some(TIME),
                format!(
                    "time {} at row {} does not increase (previous {prev})",
                    row[ti], self.len
                ),
            ));
        }
        for (col, &x) in self.data.iter_mut().zip(row) {
            col.push(x);
        }
        self.len += 1;
        Ok(())
    }

    /// Column names, in file order.
    pub fn columns(&self) -> &[String] {
        &self.columns
    }

    /// The values of a column, if present.
    pub fn column(&self, name: &str) -> Option<&[f64]> {
        self.index.get(name).map(|&i| self.data[i].as_slice())
    }

    /// Whether the log has this column.
    pub fn has(&self, name: &str) -> bool {
        self.index.contains_key(name)
    }

    /// The values of a column, or an error naming the missing column.
    pub fn require(&self, name: &str) -> Result<&[f64], LogError> {
        self.column(name).ok_or_else(|| {
            LogError::new(
                MEMORY,
                None,
                Some(name),
                "required column is missing".into(),
            )
        })
    }

    /// Number of samples (rows).
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether the log has no samples.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Non-required columns that [`Log::read_with`] dropped because a value in them was not a
    /// finite number, each with the reason (file, line, column). Empty after [`Log::read`].
    pub fn ignored(&self) -> &[LogError] {
        &self.ignored
    }

    /// Reads a log and validates every column strictly: a `t` column is required, every
    /// column must hold finite numbers (see the module documentation for all rules).
    pub fn read(path: &Path) -> Result<Log, LogError> {
        read_impl(path, &[TIME.to_string()], Strictness::All)
    }

    /// Reads a log that must contain the `required` columns (e.g. from
    /// [`required_columns`]). Required columns, and `t` if present, are validated strictly.
    /// Other columns are kept when they hold finite numbers; a non-required column with a
    /// non-number (for example a text column of a real rig) is dropped and reported in
    /// [`Log::ignored`] instead of failing the read.
    pub fn read_with(path: &Path, required: &[String]) -> Result<Log, LogError> {
        read_impl(path, required, Strictness::KeepValid)
    }

    /// The column names of a log's header line (trimmed), without reading the rest.
    pub fn header(path: &Path) -> Result<Vec<String>, LogError> {
        let file = path.display().to_string();
        let f = std::fs::File::open(path)
            .map_err(|e| LogError::new(&file, None, None, format!("cannot read file: {e}")))?;
        let mut reader = csv::ReaderBuilder::new()
            .has_headers(true)
            .flexible(true)
            .from_reader(std::io::BufReader::new(f));
        let header = reader
            .byte_headers()
            .map_err(|e| LogError::new(&file, Some(1), None, format!("malformed header: {e}")))?;
        Ok(header
            .iter()
            .map(|h| String::from_utf8_lossy(h.trim_ascii()).into_owned())
            .collect())
    }

    /// Reads only the `required` columns (and `t`) of a log, strictly; every other column is
    /// skipped without being stored. This is what the estimator commands use: memory is
    /// 8 bytes × rows × required columns, whatever else the log holds, and the file itself is
    /// streamed, never held in memory.
    pub fn read_only(path: &Path, required: &[String]) -> Result<Log, LogError> {
        read_impl(path, required, Strictness::OnlyRequired)
    }

    /// Writes the log as CSV: a temp file in the same directory, fsync, then rename, so readers
    /// never see a partial file. Values use shortest round-trip formatting (bit-exact).
    pub fn write_atomic(&self, path: &Path) -> std::io::Result<()> {
        // Streamed row by row: the text of a large log is never held in memory at once.
        crate::output::write_atomic_with(path, |w| {
            w.write_all(self.columns.join(",").as_bytes())?;
            w.write_all(b"\n")?;
            let mut buf = String::new();
            for r in 0..self.len {
                buf.clear();
                for (c, col) in self.data.iter().enumerate() {
                    if c > 0 {
                        buf.push(',');
                    }
                    format_f64(col[r], &mut buf);
                }
                buf.push('\n');
                w.write_all(buf.as_bytes())?;
            }
            Ok(())
        })
    }
}

/// Appends the shortest decimal that parses back to exactly `x`. Plain notation near unit
/// magnitudes, scientific otherwise (so 1e-300 does not print 300 zeros). Both of Rust's
/// `{}` and `{:e}` print the shortest round-trip digits.
pub fn format_f64(x: f64, out: &mut String) {
    use std::fmt::Write as _;
    let a = x.abs();
    // Writing to a String cannot fail.
    let _ = if a == 0.0 || (1e-5..1e16).contains(&a) {
        write!(out, "{x}")
    } else {
        write!(out, "{x:e}")
    };
}

pub use crate::output::write_atomic;

fn check_name(name: &str, file: &str, line: Option<usize>) -> Result<(), LogError> {
    if name.is_empty() {
        return Err(LogError::new(file, line, None, "empty column name".into()));
    }
    if name.contains([',', '"', '\n', '\r']) || name.trim() != name {
        return Err(LogError::new(
            file,
            line,
            Some(name),
            "column name must not contain commas, quotes, line breaks or surrounding spaces".into(),
        ));
    }
    Ok(())
}

/// The checks of a column set in memory: `len` values, finite, `t` increasing.
fn check_values(name: &str, values: &[f64], len: usize) -> Result<(), LogError> {
    if values.len() != len {
        return Err(LogError::new(
            MEMORY,
            None,
            Some(name),
            format!("has {} values, expected {len}", values.len()),
        ));
    }
    check_column(name, values, MEMORY)
}

fn check_column(name: &str, col: &[f64], file: &str) -> Result<(), LogError> {
    if let Some((i, x)) = col.iter().enumerate().find(|(_, x)| !x.is_finite()) {
        return Err(LogError::new(
            file,
            None,
            Some(name),
            format!("value {x} at row {i} is not finite"),
        ));
    }
    if name == TIME
        && let Some(i) = col.windows(2).position(|w| w[1] <= w[0])
    {
        return Err(LogError::new(
            file,
            None,
            Some(TIME),
            format!(
                "time {} at row {} does not increase (previous {})",
                col[i + 1],
                i + 1,
                col[i]
            ),
        ));
    }
    Ok(())
}

/// How a column fared while reading.
/// Largest number of rows reserved up front from the file size (the columns still grow past
/// it for a longer file): 2^24 rows, 40 minutes at 7 kHz.
const MAX_RESERVE_ROWS: usize = 1 << 24;

enum Slot {
    /// Values so far (validated).
    Ok(Vec<f64>),
    /// Not read (a non-required column of [`Log::read_only`]).
    Skipped,
    /// Dropped (non-required column with a bad value); the reason is in `ignored`.
    Dropped,
}

/// Which columns a read validates and keeps.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Strictness {
    /// Every column must hold finite numbers.
    All,
    /// Required columns strictly; others are kept while they hold finite numbers.
    KeepValid,
    /// Required columns strictly; others are skipped.
    OnlyRequired,
}

/// A reader that remembers the last byte it passed on (a file's last byte tells a truncated
/// last line) and whether anything but white space went through.
struct Tail<R> {
    inner: R,
    last: Option<u8>,
    content: bool,
}

impl<R: std::io::Read> std::io::Read for Tail<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        if n > 0 {
            self.last = Some(buf[n - 1]);
            self.content |= buf[..n].iter().any(|b| !b.is_ascii_whitespace());
        }
        Ok(n)
    }
}

fn read_impl(path: &Path, required: &[String], mode: Strictness) -> Result<Log, LogError> {
    let file = path.display().to_string();
    let err = |line: Option<usize>, column: Option<&str>, message: String| {
        LogError::new(&file, line, column, message)
    };
    let f =
        std::fs::File::open(path).map_err(|e| err(None, None, format!("cannot read file: {e}")))?;
    let file_len = f.metadata().map(|m| m.len()).unwrap_or(0);
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(true)
        .flexible(true) // field counts are checked here, to report the line
        .from_reader(Tail {
            inner: std::io::BufReader::with_capacity(1 << 16, f),
            last: None,
            content: false,
        });

    let header = reader
        .byte_headers()
        .map_err(|e| err(Some(1), None, format!("malformed header: {e}")))?
        .clone();
    if !reader.get_ref().content {
        return Err(err(Some(1), None, "empty file: no header row".into()));
    }
    let mut names = Vec::with_capacity(header.len());
    let mut index: HashMap<String, usize> = HashMap::with_capacity(header.len());
    for field in header.iter() {
        let name = std::str::from_utf8(field.trim_ascii())
            .map_err(|_| err(Some(1), None, "column name is not valid UTF-8".into()))?
            .to_string();
        check_name(&name, &file, Some(1))?;
        if index.insert(name.clone(), names.len()).is_some() {
            return Err(err(Some(1), Some(&name), "duplicate column name".into()));
        }
        names.push(name);
    }
    for r in required {
        if !index.contains_key(r) {
            return Err(err(
                Some(1),
                Some(r),
                "required column is missing from the header".into(),
            ));
        }
    }
    let is_strict: Vec<bool> = names
        .iter()
        .map(|n| mode == Strictness::All || n == TIME || required.contains(n))
        .collect();
    let t_index = index.get(TIME).copied();
    let mut slots: Vec<Slot> = is_strict
        .iter()
        .map(|&keep| {
            if keep || mode != Strictness::OnlyRequired {
                Slot::Ok(Vec::new())
            } else {
                Slot::Skipped
            }
        })
        .collect();
    let mut reserved = false;
    let mut ignored = Vec::new();
    let mut prev_t: Option<f64> = None;
    let mut last_line = None;
    let mut rows = 0usize;
    let mut record = csv::ByteRecord::new();
    loop {
        let more = reader.read_byte_record(&mut record).map_err(|e| {
            let line = e.position().map(|p| p.line() as usize);
            err(line, None, format!("malformed CSV: {e}"))
        })?;
        if !more {
            break;
        }
        let line = record.position().map(|p| p.line() as usize);
        if record.len() != names.len() {
            // For a short row, name the first missing column.
            let missing = names.get(record.len()).map(String::as_str);
            return Err(err(
                line,
                missing,
                format!(
                    "row has {} fields, the header has {} (truncated or malformed line)",
                    record.len(),
                    names.len()
                ),
            ));
        }
        last_line = line;
        if !reserved {
            // Room for the whole file at this row's length (+10 %), so that the columns do
            // not double past it while they grow (a doubling holds up to 2× the data).
            reserved = true;
            let row_bytes = record.as_slice().len() as u64 + record.len() as u64;
            let rows = (file_len / row_bytes.max(1)) as usize;
            let rows = (rows + rows / 10 + 16).min(MAX_RESERVE_ROWS);
            for slot in &mut slots {
                if let Slot::Ok(v) = slot {
                    v.reserve_exact(rows);
                }
            }
        }
        for (c, field) in record.iter().enumerate() {
            let Slot::Ok(values) = &mut slots[c] else {
                continue;
            };
            match parse_field(field) {
                Ok(x) => {
                    if Some(c) == t_index {
                        if let Some(p) = prev_t
                            && x <= p
                        {
                            return Err(err(
                                line,
                                Some(TIME),
                                format!("time {x} does not increase (previous row has {p})"),
                            ));
                        }
                        prev_t = Some(x);
                    }
                    values.push(x);
                }
                Err(message) => {
                    let e = err(line, Some(&names[c]), message);
                    if is_strict[c] {
                        return Err(e);
                    }
                    ignored.push(e);
                    slots[c] = Slot::Dropped;
                }
            }
        }
        rows += 1;
    }
    if rows == 0 {
        return Err(err(
            Some(2),
            None,
            "log has a header but no data rows".into(),
        ));
    }
    // A file cut inside its last number still has the right field count; the missing line
    // ending is what gives it away. Every writer of this format ends lines with a newline.
    if !matches!(reader.get_ref().last, Some(b'\n' | b'\r')) {
        return Err(err(
            last_line,
            names.last().map(String::as_str),
            "the last line has no line ending: the file looks truncated".into(),
        ));
    }
    let mut columns = Vec::new();
    let mut data = Vec::new();
    for (name, slot) in names.into_iter().zip(slots) {
        if let Slot::Ok(values) = slot {
            columns.push(name);
            data.push(values);
        }
    }
    let index = columns
        .iter()
        .enumerate()
        .map(|(i, n)| (n.clone(), i))
        .collect();
    Ok(Log {
        columns,
        index,
        data,
        len: rows,
        ignored,
    })
}

fn parse_field(field: &[u8]) -> Result<f64, String> {
    // Trimmed here rather than by the csv reader (csv::Trim), which was measurably slower.
    let text = std::str::from_utf8(field.trim_ascii())
        .map_err(|_| "value is not valid UTF-8".to_string())?;
    if text.is_empty() {
        return Err("empty value".into());
    }
    let x: f64 = text
        .parse()
        .map_err(|_| format!("'{text}' is not a number"))?;
    if !x.is_finite() {
        return Err(format!("'{text}' is not a finite number"));
    }
    Ok(x)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    fn tmpdir(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("observer-log-{tag}-{}", std::process::id()));
        let _ = std::fs::create_dir_all(&d);
        d
    }

    fn write(tag: &str, text: &str) -> PathBuf {
        let p = tmpdir(tag).join("log.csv");
        std::fs::write(&p, text).expect("write test file");
        p
    }

    fn read_err(tag: &str, text: &str, required: &[&str]) -> LogError {
        let req: Vec<String> = required.iter().map(|s| s.to_string()).collect();
        match Log::read_with(&write(tag, text), &req) {
            Ok(_) => panic!("log {tag} should have been rejected"),
            Err(e) => e,
        }
    }

    #[test]
    fn reads_by_name_in_any_order_with_extra_columns() {
        let p = write("order", "extra,x,t\n9,1.5,0\n8, 2.5 ,0.1\n");
        let log = Log::read_with(&p, &["t".into(), "x".into()]).expect("valid log");
        assert_eq!(log.len(), 2);
        assert_eq!(log.column("x"), Some(&[1.5, 2.5][..]));
        assert_eq!(log.require("t").expect("t"), &[0.0, 0.1]);
        assert_eq!(log.columns(), &["extra", "x", "t"]);
        let e = log.require("nope").expect_err("missing");
        assert_eq!(e.column.as_deref(), Some("nope"));
    }

    #[test]
    fn rejects_missing_required_column() {
        let e = read_err("missing", "t,x\n0,1\n", &["t", "x", "q_p_L"]);
        assert_eq!(e.line, Some(1));
        assert_eq!(e.column.as_deref(), Some("q_p_L"));
        assert!(e.to_string().contains(":1: column 'q_p_L':"), "{e}");
    }

    #[test]
    fn rejects_non_number_nan_and_inf() {
        let e = read_err("nonnum", "t,x\n0,1\n0.1,abc\n", &["t", "x"]);
        assert_eq!((e.line, e.column.as_deref()), (Some(3), Some("x")));
        for bad in ["NaN", "nan", "inf", "-inf", "infinity", "1e999"] {
            let e = read_err("nan", &format!("t,x\n0,1\n0.1,2\n0.2,{bad}\n"), &["x"]);
            assert_eq!((e.line, e.column.as_deref()), (Some(4), Some("x")), "{bad}");
            assert!(e.message.contains("finite"), "{bad}: {e}");
        }
        let e = read_err("emptyval", "t,x\n0,\n", &["x"]);
        assert_eq!((e.line, e.column.as_deref()), (Some(2), Some("x")));
    }

    #[test]
    fn strict_read_rejects_bad_extra_columns_lenient_read_drops_them() {
        let text = "t,x,note\n0,1,ok\n0.1,2,fine\n";
        let e = read_err("strict", text, &["t", "note"]);
        assert_eq!((e.line, e.column.as_deref()), (Some(2), Some("note")));
        let p = write("strict2", text);
        let e = Log::read(&p).expect_err("read is strict");
        assert_eq!((e.line, e.column.as_deref()), (Some(2), Some("note")));
        let log = Log::read_with(&p, &["t".into(), "x".into()]).expect("lenient");
        assert!(log.column("note").is_none());
        assert_eq!(log.ignored().len(), 1);
        assert_eq!(log.ignored()[0].column.as_deref(), Some("note"));
        assert_eq!(log.column("x"), Some(&[1.0, 2.0][..]));
    }

    #[test]
    fn rejects_time_not_increasing() {
        let e = read_err("back", "t,x\n0,1\n0.1,1\n0.05,1\n", &[]);
        assert_eq!((e.line, e.column.as_deref()), (Some(4), Some("t")));
        let e = read_err("equal", "t,x\n0,1\n0,1\n", &[]);
        assert_eq!((e.line, e.column.as_deref()), (Some(3), Some("t")));
    }

    #[test]
    fn rejects_truncated_file_and_wrong_field_count() {
        // A file cut in the middle of its last line.
        let e = read_err("trunc", "t,x,y\n0,1,2\n0.1,1", &[]);
        assert_eq!((e.line, e.column.as_deref()), (Some(3), Some("y")));
        assert!(e.message.contains("fields"), "{e}");
        // Cut inside the last number: field count is right, the line ending is missing.
        let e = read_err("trunc2", "t,x,y\n0,1,2\n0.1,1,2.7", &[]);
        assert_eq!((e.line, e.column.as_deref()), (Some(3), Some("y")));
        assert!(e.message.contains("truncated"), "{e}");
        let ok = Log::read(&write("crlf", "t,x\r\n0,1\r\n0.5,2\r\n")).expect("CRLF is fine");
        assert_eq!(ok.column("x"), Some(&[1.0, 2.0][..]));
        let e = read_err("long", "t,x\n0,1,2\n", &[]);
        assert_eq!(e.line, Some(2));
    }

    #[test]
    fn rejects_empty_file_header_only_and_duplicates() {
        let e = read_err("empty", "", &[]);
        assert_eq!(e.line, Some(1));
        let e = read_err("blank", "\n  \n", &[]);
        assert_eq!(e.line, Some(1));
        let e = read_err("header", "t,x\n", &[]);
        assert_eq!(e.line, Some(2));
        let e = read_err("dup", "t,x,x\n0,1,1\n", &[]);
        assert_eq!((e.line, e.column.as_deref()), (Some(1), Some("x")));
        let e = read_err("emptyname", "t,,x\n0,1,1\n", &[]);
        assert_eq!(e.line, Some(1));
        let e = Log::read(&write("not", "x\n1\n")).expect_err("read requires t");
        assert_eq!(e.column.as_deref(), Some("t"));
        let e = Log::read(&tmpdir("nofile").join("does-not-exist.csv")).expect_err("no file");
        assert!(e.message.contains("cannot read"), "{e}");
    }

    #[test]
    fn round_trip_is_bit_identical() {
        let cols = vec!["t".to_string(), "a".to_string(), "b".to_string()];
        let mut log = Log::new(cols);
        let specials = [
            0.1,
            -0.0,
            1.0 / 3.0,
            f64::MIN_POSITIVE,
            5e-324,
            f64::MAX,
            -f64::MAX,
            1e-7,
            123456789.12345679,
            2.0f64.powi(60),
            -1.2345678901234567e-12,
        ];
        let mut state = 0x9E37_79B9_7F4A_7C15u64;
        for i in 0..500 {
            // xorshift: arbitrary bit patterns, kept finite.
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let mut r = f64::from_bits(state);
            if !r.is_finite() {
                r = 1.5;
            }
            let s = specials[i % specials.len()];
            log.push_row(&[i as f64 * 1e-4 + 0.1, r, s])
                .expect("valid row");
        }
        let p = tmpdir("rt").join("rt.csv");
        log.write_atomic(&p).expect("write");
        let back = Log::read(&p).expect("read back");
        assert_eq!(back.columns(), log.columns());
        assert_eq!(back.len(), log.len());
        for name in log.columns() {
            let a = log.column(name).expect("col");
            let b = back.column(name).expect("col");
            for (x, y) in a.iter().zip(b) {
                assert_eq!(x.to_bits(), y.to_bits(), "column {name}: {x} vs {y}");
            }
        }
        // No temp file left behind.
        let leftovers: Vec<_> = std::fs::read_dir(tmpdir("rt"))
            .expect("dir")
            .filter_map(|e| e.ok())
            .filter(|e| e.file_name().to_string_lossy().contains(".tmp."))
            .collect();
        assert!(leftovers.is_empty());
    }

    #[test]
    fn push_row_validates() {
        let mut log = Log::new(vec!["t".into(), "x".into()]);
        assert!(log.push_row(&[0.0]).is_err());
        assert!(log.push_row(&[0.0, f64::NAN]).is_err());
        log.push_row(&[0.0, 1.0]).expect("ok");
        let e = log.push_row(&[0.0, 1.0]).expect_err("t must increase");
        assert_eq!(e.column.as_deref(), Some("t"));
        assert_eq!(log.len(), 1);
        assert!(Log::try_new(vec!["a".into(), "a".into()]).is_err());
        assert!(Log::try_new(vec!["a,b".into()]).is_err());
        let log = Log::from_columns(vec![
            ("t".into(), vec![0.0, 1.0]),
            ("x".into(), vec![3.0, 4.0]),
        ])
        .expect("ok");
        assert_eq!(log.len(), 2);
        assert!(
            Log::from_columns(vec![("t".into(), vec![0.0]), ("x".into(), vec![3.0, 4.0])]).is_err()
        );
        assert!(Log::from_columns(vec![("t".into(), vec![1.0, 0.0])]).is_err());
        let mut log = Log::default();
        log.add_column("t", vec![0.0, 1.0]).expect("ok");
        log.add_column("x", vec![5.0, 6.0]).expect("ok");
        log.set_column("x", vec![7.0, 8.0]).expect("ok");
        assert_eq!(log.column("x"), Some(&[7.0, 8.0][..]));
        assert!(log.set_column("x", vec![1.0]).is_err());
        assert!(log.set_column("x", vec![1.0, f64::INFINITY]).is_err());
        assert!(log.set_column("t", vec![1.0, 1.0]).is_err());
        assert!(log.set_column("y", vec![1.0, 2.0]).is_err());
        assert_eq!(log.column("x"), Some(&[7.0, 8.0][..]));
        assert!(log.add_column("z", vec![0.0]).is_err());
        assert!(log.add_column("t", vec![0.0, 2.0]).is_err());
    }

    #[test]
    fn required_columns_cover_design_section_6() {
        let cols = required_columns(&["a", "b"], true, true);
        assert_eq!(cols.len(), 4 + 18 + 6 + 6);
        for n in [
            "t",
            "freq_hz",
            "wind_mps",
            "pitch_deg",
            "r00",
            "r22",
            "vz",
            "q_a",
            "qd_b",
            "tau_a",
            "lc_tz",
        ] {
            assert!(cols.iter().any(|c| c == n), "{n}");
        }
        let cols = required_columns(&["a"], false, false);
        assert_eq!(
            cols,
            [
                "t",
                "freq_hz",
                "wind_mps",
                "pitch_deg",
                "q_a",
                "qd_a",
                "tau_a"
            ]
        );
    }
}
