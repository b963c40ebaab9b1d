//! Particle files: CSV files of starting states, one sphere a row.
//!
//! The first non-blank line is a header naming the columns `x,y,z,vx,vy,vz,wx,wy,wz,radius` (in
//! any order, each once, no others); every further line is one sphere in SI units: position [m],
//! velocity [m/s], angular velocity in the world frame [rad/s] and radius [m]. Blank lines and
//! lines starting with `#` are skipped. Every problem names the file and the line.

use std::path::Path;

use glam::DVec3;

use crate::errors::{CaseError, ErrorKind, Location, file_excerpt, nearest};
use crate::files::{Fingerprint, MAX_PARTICLE_FILE_BYTES, read_capped};

/// The columns of a particle file, in the order of `bench/column-10k.csv`.
pub const COLUMNS: [&str; 10] = ["x", "y", "z", "vx", "vy", "vz", "wx", "wy", "wz", "radius"];

/// Rows with problems reported one by one before the rest are counted in one message.
const MAX_ROW_ERRORS: usize = 20;

/// One sphere of a particle file.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CsvSphere {
    /// Centre [m].
    pub position: DVec3,
    /// Velocity [m/s].
    pub velocity: DVec3,
    /// Angular velocity, world frame [rad/s].
    pub angular_velocity: DVec3,
    /// Radius, > 0 [m].
    pub radius: f64,
    /// Line of the row in the file, from 1.
    pub line: usize,
}

/// Reads the particle file at `path`; `key` is the case-file key that names it, for messages.
pub fn read_particle_file(path: &Path, key: &str) -> Result<Vec<CsvSphere>, Vec<CaseError>> {
    read_particle_file_fingerprinted(path, key).map(|(spheres, _)| spheres)
}

/// As [`read_particle_file`], with the [`Fingerprint`] of the bytes the rows were read from.
///
/// # Errors
/// Every problem, each naming the file (and the line where there is one).
pub fn read_particle_file_fingerprinted(
    path: &Path,
    key: &str,
) -> Result<(Vec<CsvSphere>, Fingerprint), Vec<CaseError>> {
    let file = path.display().to_string();
    let error = |line: Option<usize>, message: String, hint: Option<String>| CaseError {
        kind: ErrorKind::ParticleFile,
        file: file.clone(),
        location: line.map(|line| Location { line, column: None }),
        key: key.to_string(),
        message,
        hint,
    };
    let text = match read_capped(path, MAX_PARTICLE_FILE_BYTES, "a particle file") {
        Ok(bytes) => match String::from_utf8(bytes) {
            Ok(t) => t,
            Err(_) => {
                return Err(vec![error(
                    None,
                    format!("particle file {file} is not UTF-8 text"),
                    Some("save it as a plain-text CSV file".into()),
                )]);
            }
        },
        Err(e) => {
            let mut err = error(None, format!("cannot read particle file {file}: {e}"), None);
            err.kind = ErrorKind::Io;
            err.hint = Some(if e.is_too_large() {
                "split the particles over several [[particle_files]]".to_string()
            } else {
                format!("`{key}` is a path relative to the case file's folder")
            });
            return Err(vec![err]);
        }
    };
    // The text is the file's bytes unchanged (they are UTF-8).
    let fingerprint = Fingerprint::of(text.as_bytes());
    parse_particle_csv(&text, &file, key).map(|spheres| (spheres, fingerprint))
}

/// Reads the text of a particle file; `file` and `key` name it in messages.
pub fn parse_particle_csv(
    text: &str,
    file: &str,
    key: &str,
) -> Result<Vec<CsvSphere>, Vec<CaseError>> {
    let error = |line: Option<usize>, message: String, hint: Option<String>| CaseError {
        kind: ErrorKind::ParticleFile,
        file: file.to_string(),
        location: line.map(|line| Location { line, column: None }),
        key: key.to_string(),
        message,
        hint,
    };
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'));
    let Some((header_line, header)) = lines.next() else {
        return Err(vec![error(
            None,
            format!("particle file {file} is empty"),
            Some(format!(
                "its first line is the header `{}`",
                COLUMNS.join(",")
            )),
        )]);
    };
    // Map each required column to its position in the header.
    let names: Vec<&str> = header.split(',').map(str::trim).collect();
    let looks_numeric = names.first().is_some_and(|n| n.parse::<f64>().is_ok());
    if !looks_numeric && !names.iter().any(|n| COLUMNS.contains(n)) {
        // Not a particle file at all (any file can be named): say so, quoting only its start.
        return Err(vec![error(
            Some(header_line),
            format!(
                "{file} is not a particle file: its first line `{}` names none of the columns",
                file_excerpt(header)
            ),
            Some(format!(
                "a particle file is a CSV file whose first line is the header `{}`; check the \
                 path in `{key}`",
                COLUMNS.join(",")
            )),
        )]);
    }
    let mut errors = Vec::new();
    let mut position = [usize::MAX; 10];
    for (i, name) in names.iter().enumerate() {
        match COLUMNS.iter().position(|c| c == name) {
            Some(c) if position[c] != usize::MAX => errors.push(error(
                Some(header_line),
                format!("the header names column `{}` twice", COLUMNS[c]),
                None,
            )),
            Some(c) => position[c] = i,
            None => {
                let suggestion = nearest(name, COLUMNS)
                    .map(|k| format!("; did you mean `{k}`?"))
                    .unwrap_or_default();
                errors.push(error(
                    Some(header_line),
                    if looks_numeric {
                        "the first line must be a header naming the columns, but it holds numbers"
                            .to_string()
                    } else {
                        format!(
                            "unknown column `{}` in the header{suggestion}",
                            file_excerpt(name)
                        )
                    },
                    Some(format!("the header is `{}`", COLUMNS.join(","))),
                ));
                if looks_numeric {
                    break;
                }
            }
        }
    }
    let missing: Vec<&str> = COLUMNS
        .iter()
        .zip(position)
        .filter(|(_, p)| *p == usize::MAX)
        .map(|(c, _)| *c)
        .collect();
    if errors.is_empty() && !missing.is_empty() {
        errors.push(error(
            Some(header_line),
            format!("the header lacks the column(s) {}", missing.join(", ")),
            Some(format!("the header is `{}`", COLUMNS.join(","))),
        ));
    }
    if !errors.is_empty() {
        return Err(errors);
    }
    let mut spheres = Vec::new();
    let mut bad_rows = 0usize;
    for (line, row) in lines {
        let fields: Vec<&str> = row.split(',').map(str::trim).collect();
        let problem = if fields.len() != names.len() {
            Some(format!(
                "the row has {} values, but the header names {} columns",
                fields.len(),
                names.len()
            ))
        } else {
            let mut values = [0.0; 10];
            let mut problem = None;
            for (c, &p) in position.iter().enumerate() {
                match fields[p].parse::<f64>() {
                    Ok(v) if v.is_finite() => values[c] = v,
                    _ => {
                        problem = Some(format!(
                            "column `{}` holds `{}`, which is not a finite number",
                            COLUMNS[c],
                            file_excerpt(fields[p])
                        ));
                        break;
                    }
                }
            }
            if problem.is_none() && values[9] <= 0.0 {
                problem = Some(format!(
                    "the radius is {}, but it must be > 0 (m)",
                    values[9]
                ));
            }
            if problem.is_none() {
                spheres.push(CsvSphere {
                    position: DVec3::new(values[0], values[1], values[2]),
                    velocity: DVec3::new(values[3], values[4], values[5]),
                    angular_velocity: DVec3::new(values[6], values[7], values[8]),
                    radius: values[9],
                    line,
                });
            }
            problem
        };
        if let Some(message) = problem {
            bad_rows += 1;
            if bad_rows <= MAX_ROW_ERRORS {
                errors.push(error(Some(line), message, None));
            }
        }
    }
    if bad_rows > MAX_ROW_ERRORS {
        errors.push(error(
            None,
            format!(
                "{} more rows have problems (only the first {MAX_ROW_ERRORS} are listed)",
                bad_rows - MAX_ROW_ERRORS
            ),
            None,
        ));
    }
    if errors.is_empty() && spheres.is_empty() {
        errors.push(error(
            Some(header_line),
            format!("particle file {file} has a header but no rows"),
            None,
        ));
    }
    if errors.is_empty() {
        Ok(spheres)
    } else {
        Err(errors)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_rows_in_header_order() {
        let s = parse_particle_csv(
            "radius,x,y,z,vx,vy,vz,wx,wy,wz\n\n# a comment\n0.003,1,2,3,4,5,6,7,8,9\n",
            "p.csv",
            "particle_files[0].file",
        )
        .unwrap();
        assert_eq!(s.len(), 1);
        assert_eq!(s[0].radius, 0.003);
        assert_eq!(s[0].position, DVec3::new(1.0, 2.0, 3.0));
        assert_eq!(s[0].angular_velocity, DVec3::new(7.0, 8.0, 9.0));
        assert_eq!(s[0].line, 4);
    }

    #[test]
    fn problems_name_the_file_and_line() {
        let e = parse_particle_csv(
            "x,y,z,vx,vy,vz,wx,wy,wz,radius\n0,0,0,0,0,0,0,0,0,0.1\n0,0,0,0,0,0,0,0,0\n0,0,0,0,0,0,0,0,0,-1\n0,0,q,0,0,0,0,0,0,1\n",
            "p.csv",
            "particle_files[0].file",
        )
        .unwrap_err();
        let text: Vec<String> = e.iter().map(|e| e.to_string()).collect();
        assert_eq!(e.len(), 3, "{text:#?}");
        assert!(text[0].starts_with("p.csv:3: "), "{text:#?}");
        assert!(
            text[1].contains("p.csv:4: ") && text[1].contains("radius"),
            "{text:#?}"
        );
        assert!(
            text[2].contains("p.csv:5: ") && text[2].contains("`z`"),
            "{text:#?}"
        );
    }

    #[test]
    fn a_bad_header_is_refused() {
        let e = parse_particle_csv("x,y,z,vx,vy,vz,wx,wy,wz,raduis\n", "p.csv", "k").unwrap_err();
        assert!(e[0].message.contains("did you mean `radius`?"), "{}", e[0]);
        let e = parse_particle_csv("1,2,3\n", "p.csv", "k").unwrap_err();
        assert!(e[0].message.contains("header"), "{}", e[0]);
        assert!(parse_particle_csv("", "p.csv", "k").is_err());
    }

    #[test]
    fn reads_the_benchmark_column() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../cases/bench/column-10k.csv");
        let s = read_particle_file(&path, "k").unwrap();
        assert_eq!(s.len(), 10_000);
        assert!(s.iter().all(|s| (s.radius - 3e-3).abs() < 1e-12));
    }
}
