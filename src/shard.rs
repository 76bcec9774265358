//! Sweeps larger than one machine: `--shard K/N` splits a run's rays into
//! `N` contiguous blocks by index and runs block `K` (0-based, as a Slurm
//! job array's or a Kubernetes Indexed Job's index is); `ulpray merge`
//! combines the shards' outputs into exactly what the unsharded run gives.
//!
//! What each command's shard writes:
//! - `trace`: its rows, with their global ray indices, after a comment line
//!   `# ulpray trace shard K/N: rays A..B of M, rays file F` ([`shard_comment`],
//!   `F` the whole rays file's fingerprint);
//! - `diff`: its tally ([`DiffTally`], a small CSV, with `--tally`), from
//!   which the merge prints the table the unsharded `diff` prints;
//! - `report`: the raw per-ray samples (`--samples`), from which the merge
//!   computes the same statistics.

use std::fmt;
use std::fmt::Write as _;
use std::ops::Range;
use std::str::FromStr;

/// Block `k` of `n` (0-based).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// Which block, `0..n`.
    pub k: u64,
    /// How many blocks.
    pub n: u64,
}

impl Shard {
    /// The whole run, unsharded.
    pub const ALL: Shard = Shard { k: 0, n: 1 };

    /// The indices of this shard's items among `count`: the `k`-th of `n`
    /// contiguous blocks, their sizes differing by at most one.
    #[must_use]
    pub fn range(self, count: usize) -> Range<usize> {
        let at = |k: u64| (u128::from(k) * count as u128 / u128::from(self.n)) as usize;
        at(self.k)..at(self.k + 1)
    }

    /// Whether this is the whole run.
    #[must_use]
    pub fn is_all(self) -> bool {
        self.n == 1
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.k, self.n)
    }
}

impl FromStr for Shard {
    type Err = String;

    /// `K/N` with `0 <= K < N`.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let bad = || format!("'{s}' is not a shard K/N (0 <= K < N, e.g. 0/4)");
        let (k, n) = s.split_once('/').ok_or_else(bad)?;
        let (k, n): (u64, u64) = (
            k.trim().parse().map_err(|_| bad())?,
            n.trim().parse().map_err(|_| bad())?,
        );
        if n == 0 || k >= n {
            return Err(bad());
        }
        Ok(Shard { k, n })
    }
}

/// A fingerprint of a whole rays file (every ray's origin, direction and
/// `tmax`, bit for bit, in order; FNV-1a): shards of different rays files
/// have different fingerprints, so their merge is refused.
#[must_use]
pub fn rays_fingerprint(rays: &[crate::geometry::Ray]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for r in rays {
        let words = [r.o.x, r.o.y, r.o.z, r.d.x, r.d.y, r.d.z, r.tmax];
        for w in words {
            for b in w.to_bits().to_le_bytes() {
                h ^= u64::from(b);
                h = h.wrapping_mul(0x0100_0000_01b3);
            }
        }
    }
    h
}

/// The comment line that opens a sharded `trace` output: the shard, its
/// rays' range, their count, and the whole rays file's fingerprint
/// ([`rays_fingerprint`]).
#[must_use]
pub fn shard_comment(shard: Shard, range: &Range<usize>, count: usize, fingerprint: u64) -> String {
    format!(
        "# ulpray trace shard {shard}: rays {}..{} of {count}, rays file {fingerprint:016x}",
        range.start, range.end
    )
}

/// Reads [`shard_comment`]'s line back: the shard, its range, the count,
/// the fingerprint.
fn parse_comment(line: &str) -> Option<(Shard, Range<usize>, usize, u64)> {
    let rest = line.strip_prefix("# ulpray trace shard ")?;
    let (shard, rest) = rest.split_once(": rays ")?;
    let (range, rest) = rest.split_once(" of ")?;
    let (count, fingerprint) = rest.split_once(", rays file ")?;
    let (a, b) = range.split_once("..")?;
    Some((
        shard.parse().ok()?,
        a.parse().ok()?..b.parse().ok()?,
        count.parse().ok()?,
        u64::from_str_radix(fingerprint, 16).ok()?,
    ))
}

/// Merges sharded `trace` outputs (each `(name, text)`) into the unsharded
/// output: the header once and every row in ray order. Errors: a file that
/// is not a shard's output, shards of different splits or counts, a shard
/// missing or given twice, rows that are not the shard's.
pub fn merge_trace(parts: &[(String, String)], header: &str) -> Result<String, String> {
    let mut shards: Vec<(u64, Range<usize>, Vec<&str>)> = Vec::new();
    let mut split: Option<(u64, usize, u64)> = None;
    for (name, text) in parts {
        let mut lines = text.lines();
        let (shard, range, count, fingerprint) = lines
            .next()
            .and_then(parse_comment)
            .ok_or_else(|| format!("{name}: not the output of `ulpray trace --shard`"))?;
        match split {
            None => split = Some((shard.n, count, fingerprint)),
            Some(s) if (s.0, s.1) != (shard.n, count) => {
                return Err(format!(
                    "{name}: shard {shard} of {count} rays, where the others are of {} shards of {} rays",
                    s.0, s.1
                ))
            }
            Some(s) if s.2 != fingerprint => {
                return Err(format!(
                    "{name}: traced from another rays file (fingerprint {fingerprint:016x}, where the others have {:016x})",
                    s.2
                ))
            }
            Some(_) => {}
        }
        if lines.next() != Some(header) {
            return Err(format!("{name}: line 2 is not the header {header}"));
        }
        let rows: Vec<&str> = lines.collect();
        for (k, row) in rows.iter().enumerate() {
            let index: Option<usize> = row.split(',').next().and_then(|f| f.parse().ok());
            if index != Some(range.start + k) {
                return Err(format!(
                    "{name}:{}: expected the row of ray {}",
                    k + 3,
                    range.start + k
                ));
            }
            if let Some(why) = crate::trace::check_row(row) {
                return Err(format!(
                    "{name}:{}: not a row of trace's output: {why}",
                    k + 3
                ));
            }
        }
        if rows.len() != range.len() {
            return Err(format!(
                "{name}: {} rows for rays {}..{}",
                rows.len(),
                range.start,
                range.end
            ));
        }
        if shards.iter().any(|s| s.0 == shard.k) {
            return Err(format!("{name}: shard {shard} given twice"));
        }
        shards.push((shard.k, range, rows));
    }
    let Some((n, count, _)) = split else {
        return Err("no shards to merge".into());
    };
    shards.sort_by_key(|s| s.0);
    let missing: Vec<String> = (0..n)
        .filter(|k| !shards.iter().any(|s| s.0 == *k))
        .map(|k| format!("{k}/{n}"))
        .collect();
    if !missing.is_empty() {
        return Err(format!("missing shards: {}", missing.join(", ")));
    }
    let mut out = String::with_capacity(64 * (count + 1));
    out.push_str(header);
    out.push('\n');
    for (_, _, rows) in &shards {
        for r in rows {
            out.push_str(r);
            out.push('\n');
        }
    }
    Ok(out)
}

/// What `diff` counts over its rays, and prints as its table; shards'
/// tallies add up to the unsharded run's.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DiffTally {
    /// Which shard this is, and how many rays in all.
    pub shard: Option<(Shard, usize)>,
    /// For a shard, the fingerprint of the whole rays file
    /// ([`rays_fingerprint`]; the camera's rays for a `diff` without one).
    pub rays_file: Option<u64>,
    /// The rays judged.
    pub rays: usize,
    /// Rays the reference could not decide (not compared).
    pub undecided: usize,
    /// The ulps beyond which a `t` is a disagreement.
    pub ulps: f64,
    /// Per method: its name and the rays where it differs from the exact
    /// answer in hit or miss, in the primitive, in `t`, and those it refused.
    pub methods: Vec<(String, [usize; 4])>,
    /// Rays where our default path and Embree differ in hit or primitive.
    pub pair_differ: usize,
    /// Of those, where the exact answer sides with ours.
    pub ours_right: usize,
    /// Of those, where it sides with Embree.
    pub embree_right: usize,
    /// Of those, where it sides with neither.
    pub neither: usize,
}

impl DiffTally {
    /// The table `diff` prints.
    #[must_use]
    pub fn table(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "{} rays ({} left undecided by the reference); disagreements with the exact answer:",
            self.rays, self.undecided
        );
        let _ = writeln!(
            s,
            "{:<18} {:>9} {:>10} {:>12} {:>9}",
            "method",
            "hit/miss",
            "primitive",
            format!("t > {} ulps", self.ulps),
            "refused"
        );
        for (n, c) in &self.methods {
            let _ = writeln!(
                s,
                "{:<18} {:>9} {:>10} {:>12} {:>9}",
                n, c[0], c[1], c[2], c[3]
            );
        }
        if self.methods.iter().any(|(_, c)| c[3] > 0) {
            let _ = writeln!(
                s,
                "refused: rays outside Embree's range (±1.844e18), not given to it and not compared; the other methods answered them"
            );
        }
        let _ = writeln!(
            s,
            "ours (qform / watertight) against embree: {} rays differ in hit or primitive; the exact answer sides with ours on {}, with Embree on {}, with neither on {}",
            self.pair_differ, self.ours_right, self.embree_right, self.neither
        );
        s
    }

    /// The tally as a small CSV (what `diff --tally` writes).
    #[must_use]
    pub fn to_csv(&self) -> String {
        let mut s = String::from("# ulpray diff tally\n");
        if let Some((shard, count)) = self.shard {
            let _ = writeln!(s, "shard,{shard},{count}");
        }
        if let Some(f) = self.rays_file {
            let _ = writeln!(s, "rays_file,{f:016x}");
        }
        let _ = writeln!(s, "rays,{}", self.rays);
        let _ = writeln!(s, "undecided,{}", self.undecided);
        let _ = writeln!(s, "ulps,{}", self.ulps);
        let _ = writeln!(
            s,
            "pair,{},{},{},{}",
            self.pair_differ, self.ours_right, self.embree_right, self.neither
        );
        for (n, c) in &self.methods {
            let _ = writeln!(s, "method,{n},{},{},{},{}", c[0], c[1], c[2], c[3]);
        }
        s
    }

    /// Reads [`DiffTally::to_csv`] back; an error names the line.
    pub fn from_csv(text: &str) -> Result<DiffTally, String> {
        let mut t = DiffTally::default();
        for (i, line) in text.lines().enumerate() {
            if line.starts_with('#') || line.is_empty() {
                continue;
            }
            let f: Vec<&str> = line.split(',').collect();
            let bad = || format!("line {}: '{line}' is not a tally line", i + 1);
            let num = |k: usize| -> Result<usize, String> {
                f.get(k).and_then(|x| x.parse().ok()).ok_or_else(bad)
            };
            match f[0] {
                "shard" => {
                    let shard = f.get(1).and_then(|x| x.parse().ok()).ok_or_else(bad)?;
                    t.shard = Some((shard, num(2)?));
                }
                "rays_file" => {
                    let f = f.get(1).and_then(|x| u64::from_str_radix(x, 16).ok());
                    t.rays_file = Some(f.ok_or_else(bad)?);
                }
                "rays" => t.rays = num(1)?,
                "undecided" => t.undecided = num(1)?,
                "ulps" => t.ulps = f.get(1).and_then(|x| x.parse().ok()).ok_or_else(bad)?,
                "pair" => {
                    (t.pair_differ, t.ours_right, t.embree_right, t.neither) =
                        (num(1)?, num(2)?, num(3)?, num(4)?);
                }
                "method" => {
                    let name = f.get(1).ok_or_else(bad)?.to_string();
                    t.methods.push((name, [num(2)?, num(3)?, num(4)?, num(5)?]));
                }
                _ => return Err(bad()),
            }
        }
        Ok(t)
    }

    /// Merges shards' tallies (each `(name, tally)`) into the unsharded
    /// run's. Errors: shards of different splits, runs or thresholds, a
    /// shard missing or given twice.
    pub fn merge(parts: &[(String, DiffTally)]) -> Result<DiffTally, String> {
        let Some((_, first)) = parts.first() else {
            return Err("no tallies to merge".into());
        };
        let Some((s0, count)) = first.shard else {
            return Err(format!("{}: not the tally of a shard", parts[0].0));
        };
        let mut seen = vec![false; s0.n as usize];
        let mut out = DiffTally {
            shard: None,
            ulps: first.ulps,
            methods: first
                .methods
                .iter()
                .map(|(n, _)| (n.clone(), [0; 4]))
                .collect(),
            ..DiffTally::default()
        };
        for (name, t) in parts {
            let Some((s, c)) = t.shard else {
                return Err(format!("{name}: not the tally of a shard"));
            };
            if s.n != s0.n || c != count {
                return Err(format!("{name}: shard {s} of {c} rays, where the first is of {} shards of {count} rays", s0.n));
            }
            if t.rays_file != first.rays_file {
                return Err(format!(
                    "{name}: judged from another rays file than {}'s",
                    parts[0].0
                ));
            }
            if t.ulps != first.ulps
                || t.methods
                    .iter()
                    .map(|m| &m.0)
                    .ne(first.methods.iter().map(|m| &m.0))
            {
                return Err(format!("{name}: a different --ulps or method list"));
            }
            if std::mem::replace(&mut seen[s.k as usize], true) {
                return Err(format!("{name}: shard {s} given twice"));
            }
            out.rays += t.rays;
            out.undecided += t.undecided;
            out.pair_differ += t.pair_differ;
            out.ours_right += t.ours_right;
            out.embree_right += t.embree_right;
            out.neither += t.neither;
            for (o, (_, c)) in out.methods.iter_mut().zip(&t.methods) {
                for (x, y) in o.1.iter_mut().zip(c) {
                    *x += y;
                }
            }
        }
        let missing: Vec<String> = (0..s0.n)
            .filter(|k| !seen[*k as usize])
            .map(|k| format!("{k}/{}", s0.n))
            .collect();
        if !missing.is_empty() {
            return Err(format!("missing shards: {}", missing.join(", ")));
        }
        Ok(out)
    }
}

/// The files of `ulpray merge`, each as its name and its text.
///
/// # Errors
/// A file that cannot be read, named.
pub fn read_parts(files: &[std::path::PathBuf]) -> Result<Vec<(String, String)>, String> {
    files
        .iter()
        .map(|f| {
            crate::input::read_text(f)
                .map(|text| (f.display().to_string(), text))
                .map_err(|e| format!("cannot read '{}': {e}", f.display()))
        })
        .collect()
}

/// Each shard's text (`parts`: a file's name and its text) read by `parse`,
/// with its file's name; an error names the file.
///
/// # Errors
/// The first shard `parse` refuses, named.
pub fn parse_parts<T>(
    parts: &[(String, String)],
    parse: impl Fn(&str) -> Result<T, String>,
) -> Result<Vec<(String, T)>, String> {
    parts
        .iter()
        .map(|(n, t)| {
            parse(t)
                .map(|x| (n.clone(), x))
                .map_err(|e| format!("{n}: {e}"))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_cover_every_index_once() {
        for count in [0, 1, 7, 100, 1001] {
            for n in [1, 2, 3, 8, 13] {
                let mut next = 0;
                for k in 0..n {
                    let r = Shard { k, n }.range(count);
                    assert_eq!(r.start, next);
                    next = r.end;
                }
                assert_eq!(next, count);
            }
        }
        assert_eq!("3/4".parse::<Shard>(), Ok(Shard { k: 3, n: 4 }));
        for bad in ["4/4", "1/0", "x/2", "1", "-1/2"] {
            assert!(bad.parse::<Shard>().is_err(), "{bad}");
        }
    }

    #[test]
    fn trace_merge_checks_what_it_is_given() {
        let h = crate::trace::OUT_HEADER;
        let part = |k: u64, rows: &str| {
            let s = Shard { k, n: 2 };
            let r = s.range(3);
            (
                format!("p{k}"),
                format!("{}\n{h}\n{rows}", shard_comment(s, &r, 3, 7)),
            )
        };
        let (miss, hit) = (",0,,,,,,,,,,,", ",1,2,0,0,1,0,0,1,0.5,0.25,1,0");
        let a = part(0, &format!("0{hit}\n"));
        let b = part(1, &format!("1{miss}\n2{hit}\n"));
        assert_eq!(
            merge_trace(&[b.clone(), a.clone()], h).unwrap(),
            format!("{h}\n0{hit}\n1{miss}\n2{hit}\n")
        );
        assert!(merge_trace(std::slice::from_ref(&a), h)
            .unwrap_err()
            .contains("missing shards: 1/2"));
        assert!(merge_trace(&[a.clone(), a.clone(), b.clone()], h).is_err());
        assert!(merge_trace(&[a.clone(), part(1, &format!("1{miss}\n"))], h)
            .unwrap_err()
            .contains("1 rows"));
        // rows that are not trace's: a hit without its values, a miss with
        // values, a hit field that is neither
        for (row, why) in [
            ("1,1,,,,,,,,,,,", "t '' of a hit is not a number"),
            ("1,0,2,,,,,,,,,,", "values after its hit field"),
            ("1,2,,,,,,,,,,,", "hit '2' is not 0 or 1"),
            ("1,0,,", "4 fields where the header has 13"),
        ] {
            let bad = part(1, &format!("{row}\n2{hit}\n"));
            let e = merge_trace(&[a.clone(), bad], h).unwrap_err();
            assert!(e.contains(why), "{row}: {e}");
        }
    }
}
