//! TOML text a person can read: `drum config` and `resolved.toml`.
//!
//! The `toml` crate writes every float in positional notation, so that a
//! bridge volume reads `0.000000000000000047123889803846887`. This module
//! rewrites each float literal in its shortest round-trip form, in scientific
//! notation outside [1e-3, 1e7) (`4.7123889803846887e-17`), and labels the
//! pair and wall tables of `[derived]` with the classes they join. Only
//! presentation changes: every number parses back to the same f64.

/// Shortest round-trip text of `x`: positional in [1e-3, 1e7), else scientific.
pub fn float_text(x: f64) -> String {
    let a = x.abs();
    if x == 0.0 || !x.is_finite() || (1e-3..1e7).contains(&a) {
        let s = format!("{x:?}");
        match s.as_str() {
            "NaN" => "nan".into(),
            "inf" => "inf".into(),
            "-inf" => "-inf".into(),
            _ => s,
        }
    } else {
        format!("{x:e}")
    }
}

/// A TOML float literal as the `toml` crate writes it (digits, one point, maybe a sign).
fn is_float_literal(token: &str) -> bool {
    let t = token.strip_prefix('-').unwrap_or(token);
    let mut parts = t.splitn(2, '.');
    let (int, frac) = (parts.next().unwrap_or(""), parts.next());
    matches!(frac, Some(f) if !f.is_empty() && f.bytes().all(|b| b.is_ascii_digit()))
        && !int.is_empty()
        && int.bytes().all(|b| b.is_ascii_digit())
}

fn rewrite_token(token: &str) -> String {
    let trimmed = token.trim();
    if is_float_literal(trimmed) {
        if let Ok(x) = trimmed.parse::<f64>() {
            return token.replacen(trimmed, &float_text(x), 1);
        }
    }
    token.to_string()
}

/// The value part of a `key = value` line with its float literals rewritten
/// (a bare float, or an inline array of them; strings and tables untouched).
fn rewrite_value(value: &str) -> String {
    let v = value.trim();
    if let Some(inner) = v.strip_prefix('[').and_then(|s| s.strip_suffix(']')) {
        if inner.contains('"') || inner.contains('[') || inner.contains('{') {
            return value.to_string();
        }
        let items: Vec<String> = inner.split(',').map(rewrite_token).collect();
        format!("[{}]", items.join(","))
    } else {
        rewrite_token(value)
    }
}

/// Rewrites the float literals of TOML text (as the `toml` crate writes it:
/// one `key = value` per line, inline arrays on one line) and puts `labels[k]`
/// as a comment line above the k-th occurrence of each `[[header]]` named in
/// `labels`.
pub fn readable(text: &str, labels: &[(&str, Vec<String>)]) -> String {
    let mut seen = vec![0usize; labels.len()];
    let mut out = String::with_capacity(text.len());
    for line in text.lines() {
        if let Some(k) = labels.iter().position(|(header, _)| line.trim() == *header) {
            if let Some(label) = labels[k].1.get(seen[k]) {
                out.push_str("# ");
                out.push_str(label);
                out.push('\n');
            }
            seen[k] += 1;
            out.push_str(line);
        } else if line.trim_start().starts_with('#') || line.trim_start().starts_with('[') {
            out.push_str(line);
        } else if let Some((key, value)) = line.split_once(" = ") {
            out.push_str(key);
            out.push_str(" = ");
            out.push_str(&rewrite_value(value));
        } else {
            out.push_str(line);
        }
        out.push('\n');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn floats_are_shortest_round_trip_and_parse_back() {
        for x in [
            0.0,
            1.0,
            0.072,
            9.999999999999999e-6,
            4.7123889803846887e-17,
            422064.0,
            1.5e7,
            -3.25e-9,
            0.001,
        ] {
            let s = float_text(x);
            assert_eq!(s.parse::<f64>().unwrap().to_bits(), x.to_bits(), "{s}");
        }
        assert_eq!(float_text(4.7123889803846887e-17), "4.7123889803846887e-17");
        assert_eq!(float_text(0.072), "0.072");
        assert_eq!(float_text(1.0), "1.0");
        assert_eq!(float_text(1.5e7), "1.5e7");
    }

    #[test]
    fn rewriting_keeps_strings_integers_and_reads_back_the_same_values() {
        let text = "name = \"a 0.5 b\"\ncount = 5000\nx = 0.0000000000018325957145940453\n\
                    v = [0.000000000000000047123889803846887, 1.5]\n[[derived.pairs]]\nm = 0.5\n";
        let labels = [("[[derived.pairs]]", vec!["class 0 - class 0".to_string()])];
        let out = readable(text, &labels);
        assert!(out.contains("x = 1.8325957145940453e-12\n"), "{out}");
        assert!(out.contains("v = [4.7123889803846887e-17, 1.5]\n"), "{out}");
        assert!(out.contains("name = \"a 0.5 b\"\ncount = 5000\n"), "{out}");
        assert!(
            out.contains("# class 0 - class 0\n[[derived.pairs]]\n"),
            "{out}"
        );
        let before: toml::Value = toml::from_str(text).unwrap();
        let after: toml::Value = toml::from_str(&out).unwrap();
        assert_eq!(before, after);
    }
}
