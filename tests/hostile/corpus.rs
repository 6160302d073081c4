//! The hostile-file corpus: crafted dataset files in every format `aeirl dataset` reads (the
//! project's `.npz`, D4RL and Minari HDF5, Minari folders) and some special paths, each with what a
//! reader must say of it: valid, invalid (with words its one error line must hold), or either (byte
//! mutations, where only a clean answer is required).

use aeirl_core::dataset::{Dataset, Metadata};
use aeirl_core::npz::{Array, Arrays};
use hdf5_pure::{AttrValue, EnumTypeBuilder, FileBuilder, make_i8_type};
use rand::{Rng, SeedableRng};
use std::io::Write;
use std::path::{Path, PathBuf};

/// What reading a file must give.
#[derive(Clone, Debug)]
pub enum Expect {
    Valid,
    /// Refused, with one error line holding this text (case-insensitive).
    Invalid(&'static str),
    /// Either, cleanly.
    Either,
}

pub struct Case {
    pub name: String,
    pub path: PathBuf,
    pub expect: Expect,
}

/// The base dataset: 3 episodes (a termination, a time-out, an unfinished tail) of 3-D observations
/// and 2-D actions, with simulator states and metadata.
pub fn base() -> Dataset {
    let mut d = Dataset::new(3, 2);
    let lengths = [5, 4, 3];
    let mut row = 0.0f64;
    for (e, len) in lengths.iter().enumerate() {
        for t in 0..*len {
            let obs = [row * 0.1, -row * 0.2, 1.0 + row];
            let next = [obs[0] + 0.1, obs[1] - 0.2, obs[2] + 1.0];
            let last = t + 1 == *len;
            d.push(
                &obs,
                &[(row * 0.05) as f32, -0.5],
                1.0 + row * 0.01,
                &next,
                last && e == 0,
                last && e == 1,
                Some((&[row, row + 1.0], &[row * 2.0])),
            );
            row += 1.0;
        }
    }
    d.metadata = Metadata {
        env_id: String::new(),
        policy: "crafted".into(),
        seed: 7,
        num_episodes: 3,
        episode_returns: d.episode_returns(),
    };
    d
}

/// An `.npy` member from its parts: a dtype string, the order, a shape as written in the header,
/// and raw element bytes.
pub fn npy(descr: &str, fortran: bool, shape: &str, data: &[u8]) -> Vec<u8> {
    let mut header = format!(
        "{{'descr': '{descr}', 'fortran_order': {}, 'shape': {shape}, }}",
        if fortran { "True" } else { "False" }
    );
    while (10 + header.len() + 1) % 64 != 0 {
        header.push(' ');
    }
    header.push('\n');
    let mut out = b"\x93NUMPY\x01\x00".to_vec();
    out.extend((header.len() as u16).to_le_bytes());
    out.extend(header.as_bytes());
    out.extend(data);
    out
}

fn f32s(v: &[f32]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}
fn f64s(v: &[f64]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

/// An archive's members: name (without `.npy`) and bytes.
type Members = Vec<(String, Vec<u8>)>;

fn members(a: &Arrays) -> Members {
    a.iter().map(|(k, v)| (k.clone(), v.to_npy())).collect()
}

fn set(m: &mut Members, key: &str, bytes: Vec<u8>) {
    m.retain(|(k, _)| k != key);
    m.push((key.to_string(), bytes));
}

/// Writes members as a zip (deflated or stored, no zip64 fields).
fn zip_bytes(m: &Members, stored: bool) -> Vec<u8> {
    let mut zip = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    let options = zip::write::SimpleFileOptions::default().compression_method(if stored {
        zip::CompressionMethod::Stored
    } else {
        zip::CompressionMethod::Deflated
    });
    for (name, bytes) in m {
        let name = if name.contains('.') {
            name.clone()
        } else {
            format!("{name}.npy")
        };
        zip.start_file(name, options).unwrap();
        zip.write_all(bytes).unwrap();
    }
    zip.finish().unwrap().into_inner()
}

/// The offsets of a zip's central-directory entries (signature PK\1\2).
fn central_entries(z: &[u8]) -> Vec<usize> {
    (0..z.len().saturating_sub(4))
        .filter(|&i| &z[i..i + 4] == b"PK\x01\x02")
        .collect()
}

/// The offsets of a zip's local headers (signature PK\3\4).
fn local_entries(z: &[u8]) -> Vec<usize> {
    (0..z.len().saturating_sub(4))
        .filter(|&i| &z[i..i + 4] == b"PK\x03\x04")
        .collect()
}

/// Rewrites every little-endian u64 `from` of an HDF5 file to `to` (a dataspace's dimension), then
/// recomputes the checksum of every version-2 object header. Returns how many were rewritten.
fn patch_dimension(bytes: &mut [u8], from: u64, to: u64) -> usize {
    let (f, t) = (from.to_le_bytes(), to.to_le_bytes());
    let mut n = 0;
    let mut i = 0;
    while i + 8 <= bytes.len() {
        if bytes[i..i + 8] == f {
            bytes[i..i + 8].copy_from_slice(&t);
            n += 1;
            i += 8;
        } else {
            i += 1;
        }
    }
    let mut at = 0;
    while let Some(p) = bytes[at..].windows(4).position(|w| w == b"OHDR") {
        let start = at + p;
        at = start + 4;
        let flags = bytes[start + 5];
        let mut pos = start + 6;
        if flags & 0x20 != 0 {
            pos += 16;
        }
        if flags & 0x10 != 0 {
            pos += 4;
        }
        let width = 1usize << (flags & 3);
        let mut size = [0u8; 8];
        size[..width].copy_from_slice(&bytes[pos..pos + width]);
        let end = pos + width + u64::from_le_bytes(size) as usize;
        if end + 4 > bytes.len() {
            continue;
        }
        let sum = lookup3(&bytes[start..end]);
        bytes[end..end + 4].copy_from_slice(&sum.to_le_bytes());
    }
    n
}

/// Bob Jenkins' lookup3 `hashlittle` with initial value 0: HDF5's metadata checksum.
fn lookup3(data: &[u8]) -> u32 {
    fn mix(a: &mut u32, b: &mut u32, c: &mut u32) {
        *a = a.wrapping_sub(*c) ^ c.rotate_left(4);
        *c = c.wrapping_add(*b);
        *b = b.wrapping_sub(*a) ^ a.rotate_left(6);
        *a = a.wrapping_add(*c);
        *c = c.wrapping_sub(*b) ^ b.rotate_left(8);
        *b = b.wrapping_add(*a);
        *a = a.wrapping_sub(*c) ^ c.rotate_left(16);
        *c = c.wrapping_add(*b);
        *b = b.wrapping_sub(*a) ^ a.rotate_left(19);
        *a = a.wrapping_add(*c);
        *c = c.wrapping_sub(*b) ^ b.rotate_left(4);
        *b = b.wrapping_add(*a);
    }
    fn last(a: &mut u32, b: &mut u32, c: &mut u32) {
        *c = (*c ^ *b).wrapping_sub(b.rotate_left(14));
        *a = (*a ^ *c).wrapping_sub(c.rotate_left(11));
        *b = (*b ^ *a).wrapping_sub(a.rotate_left(25));
        *c = (*c ^ *b).wrapping_sub(b.rotate_left(16));
        *a = (*a ^ *c).wrapping_sub(c.rotate_left(4));
        *b = (*b ^ *a).wrapping_sub(a.rotate_left(14));
        *c = (*c ^ *b).wrapping_sub(b.rotate_left(24));
    }
    let word = |k: &[u8]| u32::from_le_bytes([k[0], k[1], k[2], k[3]]);
    let mut a = 0xdead_beefu32.wrapping_add(data.len() as u32);
    let (mut b, mut c) = (a, a);
    let mut k = data;
    while k.len() > 12 {
        a = a.wrapping_add(word(&k[0..4]));
        b = b.wrapping_add(word(&k[4..8]));
        c = c.wrapping_add(word(&k[8..12]));
        mix(&mut a, &mut b, &mut c);
        k = &k[12..];
    }
    if k.is_empty() {
        return c;
    }
    let mut tail = [0u8; 12];
    tail[..k.len()].copy_from_slice(k);
    a = a.wrapping_add(word(&tail[0..4]));
    b = b.wrapping_add(word(&tail[4..8]));
    c = c.wrapping_add(word(&tail[8..12]));
    last(&mut a, &mut b, &mut c);
    c
}

/// The checksums `patch_dimension` writes are the writer's own (on a file it leaves unchanged).
pub fn checksums_match_the_writer() -> bool {
    let bytes = D4rl::from(&base()).bytes(|_| {});
    let mut patched = bytes.clone();
    patch_dimension(&mut patched, u64::MAX - 12345, 0) == 0
        && bytes.windows(4).any(|w| w == b"OHDR")
        && patched == bytes
}

struct Corpus {
    dir: PathBuf,
    cases: Vec<Case>,
}

impl Corpus {
    fn file(&mut self, name: &str, ext: &str, bytes: &[u8], expect: Expect) {
        let path = self
            .dir
            .join(format!("{:03}-{name}.{ext}", self.cases.len()));
        std::fs::write(&path, bytes).unwrap();
        self.cases.push(Case {
            name: name.to_string(),
            path,
            expect,
        });
    }
    fn npz(&mut self, name: &str, m: &Members, expect: Expect) {
        self.file(name, "npz", &zip_bytes(m, false), expect);
    }
    fn path(&mut self, name: &str, path: PathBuf, expect: Expect) {
        self.cases.push(Case {
            name: name.to_string(),
            path,
            expect,
        });
    }
}

/// Writes the corpus under `dir` and returns its cases.
pub fn write(dir: &Path) -> Vec<Case> {
    let mut c = Corpus {
        dir: dir.to_path_buf(),
        cases: Vec::new(),
    };
    npz_cases(&mut c);
    d4rl_cases(&mut c);
    minari_cases(&mut c);
    special_paths(&mut c);
    c.cases
}

/// The keys without which a file is no dataset (`actions` is optional: a file without it holds
/// states only).
const REQUIRED: [&str; 5] = [
    "observations",
    "next_observations",
    "rewards",
    "terminals",
    "timeouts",
];

fn npz_cases(c: &mut Corpus) {
    use Expect::*;
    let d = base();
    let n = d.len();
    let a = d.to_arrays();
    let m = members(&a);

    // Valid variants.
    c.npz("npz-base", &m, Valid);
    c.file("npz-stored", "npz", &zip_bytes(&m, true), Valid);
    let widened: Vec<f64> = d.observations.iter().map(|&x| x as f64).collect();
    let mut v = m.clone();
    set(
        &mut v,
        "observations",
        npy("<f8", false, &format!("({n}, 3)"), &f64s(&widened)),
    );
    c.npz("npz-obs-float64", &v, Valid);
    let mut v = m.clone();
    let be: Vec<u8> = d
        .observations
        .iter()
        .flat_map(|x| x.to_be_bytes())
        .collect();
    set(
        &mut v,
        "observations",
        npy(">f4", false, &format!("({n}, 3)"), &be),
    );
    c.npz("npz-obs-big-endian", &v, Valid);
    let mut fortran = vec![0f32; n * 3];
    for i in 0..n {
        for j in 0..3 {
            fortran[j * n + i] = d.observations[i * 3 + j];
        }
    }
    let mut v = m.clone();
    set(
        &mut v,
        "observations",
        npy("<f4", true, &format!("({n}, 3)"), &f32s(&fortran)),
    );
    c.npz("npz-obs-fortran-order", &v, Valid);
    let flag_bytes = |descr: &str, flags: &[bool]| -> Vec<u8> {
        match descr {
            "|u1" => flags.iter().map(|&f| f as u8).collect(),
            "<i8" => flags
                .iter()
                .flat_map(|&f| (f as i64).to_le_bytes())
                .collect(),
            "<f4" => flags
                .iter()
                .flat_map(|&f| (f as u8 as f32).to_le_bytes())
                .collect(),
            "<f8" => flags
                .iter()
                .flat_map(|&f| (f as u8 as f64).to_le_bytes())
                .collect(),
            _ => unreachable!(),
        }
    };
    for descr in ["|u1", "<i8", "<f4", "<f8"] {
        for key in ["terminals", "timeouts"] {
            let flags = if key == "terminals" {
                &d.terminals
            } else {
                &d.timeouts
            };
            let mut v = m.clone();
            set(
                &mut v,
                key,
                npy(descr, false, &format!("({n},)"), &flag_bytes(descr, flags)),
            );
            c.npz(&format!("npz-{key}-as-{}", &descr[1..]), &v, Valid);
        }
    }
    let mut v = m.clone();
    v.retain(|(k, _)| !k.starts_with("infos/"));
    c.npz("npz-without-states", &v, Valid);
    let mut v = m.clone();
    v.retain(|(k, _)| !k.starts_with("metadata/"));
    c.npz("npz-without-metadata", &v, Valid);
    let mut v = m.clone();
    v.push(("junk".into(), b"not an array at all".to_vec()));
    c.npz("npz-unused-garbage-member", &v, Valid);
    let mut v = m.clone();
    v.push(("README.txt".into(), b"notes".to_vec()));
    c.npz("npz-non-array-member", &v, Valid);
    let rewards64: Vec<f64> = d.rewards.iter().map(|&r| r as f64).collect();
    let mut v = m.clone();
    set(
        &mut v,
        "rewards",
        npy("<f8", false, &format!("({n},)"), &f64s(&rewards64)),
    );
    c.npz("npz-rewards-float64", &v, Valid);
    let mut v = m.clone();
    set(
        &mut v,
        "rewards",
        npy(
            "<i8",
            false,
            &format!("({n},)"),
            &(0..n as i64)
                .flat_map(|i| i.to_le_bytes())
                .collect::<Vec<_>>(),
        ),
    );
    c.npz("npz-rewards-int64", &v, Valid);
    // Highly compressible and large: 200,000 rows of zeros, a valid file of a few hundred KB.
    let mut big = Dataset::new(3, 2);
    for i in 0..200_000 {
        big.push(
            &[0.0; 3],
            &[0.0; 2],
            0.0,
            &[0.0; 3],
            false,
            i % 1000 == 999,
            None,
        );
    }
    c.npz(
        "npz-large-and-compressible",
        &members(&big.to_arrays()),
        Valid,
    );

    // Missing and mis-shaped arrays.
    for key in REQUIRED {
        let mut v = m.clone();
        v.retain(|(k, _)| k != key);
        let msg: &'static str = Box::leak(format!("missing key `{key}`").into_boxed_str());
        c.npz(&format!("npz-missing-{key}"), &v, Invalid(msg));
    }
    let mut v = m.clone();
    v.retain(|(k, _)| k != "actions");
    c.npz("npz-without-actions-states-only", &v, Valid);
    for key in REQUIRED
        .iter()
        .chain(&["actions", "infos/qpos", "infos/qvel"])
    {
        let arr = &a[*key];
        let cols = arr.shape.get(1).copied().unwrap_or(1);
        let mut short = arr.clone();
        short.shape[0] = n - 1;
        short.data = match &arr.data {
            aeirl_core::npz::Data::F32(x) => {
                aeirl_core::npz::Data::F32(x[..(n - 1) * cols].to_vec())
            }
            aeirl_core::npz::Data::F64(x) => {
                aeirl_core::npz::Data::F64(x[..(n - 1) * cols].to_vec())
            }
            aeirl_core::npz::Data::Bool(x) => aeirl_core::npz::Data::Bool(x[..n - 1].to_vec()),
            _ => unreachable!(),
        };
        let mut v = m.clone();
        set(&mut v, key, short.to_npy());
        let msg = "has shape";
        c.npz(
            &format!("npz-{}-one-row-short", key.replace('/', "-")),
            &v,
            Invalid(msg),
        );
    }
    let mut v = m.clone();
    set(
        &mut v,
        "next_observations",
        Array::f32(vec![n, 4], vec![0.0; n * 4]).to_npy(),
    );
    c.npz(
        "npz-next-observations-wrong-width",
        &v,
        Invalid("has 4 columns, expected 3"),
    );
    let mut v = m.clone();
    set(&mut v, "actions", Array::f32(vec![n, 0], vec![]).to_npy());
    c.npz("npz-actions-no-columns", &v, Invalid("0 columns"));
    let mut v = m.clone();
    for key in ["observations", "next_observations"] {
        set(&mut v, key, Array::f32(vec![0, 3], vec![]).to_npy());
    }
    c.npz("npz-no-rows", &v, Invalid("no transitions"));
    let mut v = m.clone();
    set(
        &mut v,
        "observations",
        Array::f32(vec![n * 3], d.observations.clone()).to_npy(),
    );
    c.npz("npz-observations-1d", &v, Invalid("must be 2-D"));
    let mut v = m.clone();
    set(
        &mut v,
        "observations",
        Array::f32(vec![n, 3, 1], d.observations.clone()).to_npy(),
    );
    c.npz("npz-observations-3d", &v, Invalid("must be 2-D"));

    // Headers that claim more than there is, or sizes that overflow.
    for key in REQUIRED.into_iter().chain(["actions"]) {
        let arr = &a[key];
        let mut bytes = arr.to_npy();
        let text = String::from_utf8_lossy(&bytes[10..]).into_owned();
        let old = format!("({n},");
        let at = text.find(&old).unwrap() + 10;
        let new = format!("({},", n + 1);
        assert_eq!(old.len(), new.len(), "same header length");
        bytes[at..at + new.len()].copy_from_slice(new.as_bytes());
        let mut v = m.clone();
        set(&mut v, key, bytes);
        c.npz(
            &format!("npz-{key}-header-claims-a-row-more"),
            &v,
            Invalid("needs"),
        );
    }
    for (name, shape, msg) in [
        ("overflow-product", "(9223372036854775808, 2)", "overflow"),
        (
            "overflow-dimension",
            "(99999999999999999999999, 3)",
            "not a size",
        ),
        ("negative-dimension", "(-1, 3)", "not a size"),
        ("huge-claim", "(1000000000000, 3)", "needs"),
    ] {
        let mut v = m.clone();
        set(
            &mut v,
            "observations",
            npy("<f4", false, shape, &f32s(&d.observations)),
        );
        c.npz(&format!("npz-observations-{name}"), &v, Invalid(msg));
    }
    let mut v = m.clone();
    set(
        &mut v,
        "metadata/num_episodes",
        npy(
            "<i8",
            false,
            "(9223372036854775807, 9223372036854775807)",
            &3i64.to_le_bytes(),
        ),
    );
    c.npz("npz-metadata-overflowing-shape", &v, Invalid("overflow"));
    // A header of 182 bytes (a length byte past 0x7f) and one with the key in double quotes.
    let ones = ", 1".repeat(40);
    let long = format!("(4294967296, 4294967296{ones})");
    let mut v = m.clone();
    let bytes = npy("<f4", false, &long, &f32s(&d.observations));
    assert!(bytes[8] >= 0x80, "a long header: {}", bytes[8]);
    set(&mut v, "observations", bytes);
    c.npz(
        "npz-observations-long-header-overflow",
        &v,
        Invalid("overflow"),
    );
    let mut quoted = npy(
        "<f4",
        false,
        "(9223372036854775808, 2)",
        &f32s(&d.observations),
    );
    let text = String::from_utf8_lossy(&quoted[10..]).replace("'shape'", "\"shape\"");
    quoted.truncate(10);
    quoted.extend(text.as_bytes());
    let mut v = m.clone();
    set(&mut v, "observations", quoted);
    c.npz(
        "npz-observations-double-quoted-overflow",
        &v,
        Invalid("observations"),
    );

    // Values: non-finite (also once in float32), flags that are not flags, wrong dtypes.
    for key in [
        "observations",
        "next_observations",
        "actions",
        "rewards",
        "infos/qpos",
        "infos/qvel",
    ] {
        for (label, bad) in [("nan", f64::NAN), ("inf", f64::INFINITY)] {
            let mut arr = a[key].clone();
            let len = arr.len();
            let values: Vec<f64> = (0..len)
                .map(|i| if i == len / 2 { bad } else { 0.5 })
                .collect();
            arr.data = aeirl_core::npz::Data::F64(values);
            let mut v = m.clone();
            set(&mut v, key, arr.to_npy());
            c.npz(
                &format!("npz-{}-{label}", key.replace('/', "-")),
                &v,
                Invalid("non-finite"),
            );
        }
    }
    for key in ["observations", "next_observations", "actions", "rewards"] {
        let mut arr = a[key].clone();
        let len = arr.len();
        arr.data =
            aeirl_core::npz::Data::F64((0..len).map(|i| if i == 1 { 1e39 } else { 0.5 }).collect());
        let mut v = m.clone();
        set(&mut v, key, arr.to_npy());
        c.npz(
            &format!("npz-{key}-beyond-float32"),
            &v,
            Invalid("non-finite"),
        );
    }
    for (label, key, value) in [
        ("half", "terminals", 0.5),
        ("two", "timeouts", 2.0),
        ("minus-one", "terminals", -1.0),
    ] {
        let values: Vec<f64> = (0..n).map(|i| if i == 2 { value } else { 0.0 }).collect();
        let mut v = m.clone();
        set(&mut v, key, Array::f64(vec![n], values).to_npy());
        c.npz(&format!("npz-{key}-{label}"), &v, Invalid("a flag is"));
    }
    let mut v = m.clone();
    set(&mut v, "terminals", Array::string("yes").to_npy());
    c.npz("npz-terminals-string", &v, Invalid("terminals"));
    let mut v = m.clone();
    set(&mut v, "observations", Array::string("obs").to_npy());
    c.npz("npz-observations-string", &v, Invalid("observations"));
    let mut v = m.clone();
    set(
        &mut v,
        "actions",
        npy(
            "[('a', '<f4'), ('b', '<f4')]",
            false,
            &format!("({n},)"),
            &f32s(&d.actions),
        ),
    );
    c.npz("npz-actions-structured", &v, Invalid("actions"));
    let mut v = m.clone();
    set(
        &mut v,
        "actions",
        npy("<c8", false, &format!("({n},)"), &f32s(&d.actions)),
    );
    c.npz("npz-actions-complex", &v, Invalid("unsupported dtype"));
    let mut v = m.clone();
    set(
        &mut v,
        "rewards",
        npy("<q9", false, &format!("({n},)"), &[0u8; 64]),
    );
    c.npz("npz-rewards-garbage-dtype", &v, Invalid("rewards"));
    let mut v = m.clone();
    let mut bad_magic = a["rewards"].to_npy();
    bad_magic[1] = b'X';
    set(&mut v, "rewards", bad_magic);
    c.npz("npz-rewards-bad-magic", &v, Invalid("rewards"));
    let mut v = m.clone();
    let mut cut = a["actions"].to_npy();
    cut.pop();
    set(&mut v, "actions", cut);
    c.npz("npz-actions-data-one-byte-short", &v, Invalid("actions"));
    for (label, key, array, msg) in [
        (
            "num-episodes-negative",
            "metadata/num_episodes",
            Array::scalar_i64(-1),
            "num_episodes",
        ),
        (
            "num-episodes-fraction",
            "metadata/num_episodes",
            Array::f64(vec![], vec![1.5]),
            "num_episodes",
        ),
        (
            "num-episodes-string",
            "metadata/num_episodes",
            Array::string("3"),
            "num_episodes",
        ),
        (
            "env-id-number",
            "metadata/env_id",
            Array::scalar_i64(5),
            "env_id",
        ),
        (
            "seed-array",
            "metadata/seed",
            Array::f64(vec![2], vec![1.0, 2.0]),
            "seed",
        ),
        (
            "returns-string",
            "metadata/episode_returns",
            Array::string("1,2"),
            "episode_returns",
        ),
    ] {
        let mut v = m.clone();
        set(&mut v, key, array.to_npy());
        c.npz(&format!("npz-metadata-{label}"), &v, Invalid(msg));
    }

    // Archives that lie or are broken.
    let stored = zip_bytes(&m, true);
    let mut claim = stored.clone();
    for at in central_entries(&claim) {
        claim[at + 24..at + 28].copy_from_slice(&0xFFFF_FFF0u32.to_le_bytes());
    }
    c.file(
        "npz-directory-claims-4-gb",
        "npz",
        &claim,
        Invalid("cannot hold"),
    );
    let deflated = zip_bytes(&m, false);
    let mut claim = deflated.clone();
    for at in central_entries(&claim) {
        claim[at + 24..at + 28].copy_from_slice(&0xFFFF_FFF0u32.to_le_bytes());
    }
    c.file(
        "npz-deflated-directory-claims-4-gb",
        "npz",
        &claim,
        Invalid("cannot hold"),
    );
    let mut method = deflated.clone();
    for at in central_entries(&method) {
        method[at + 10..at + 12].copy_from_slice(&12u16.to_le_bytes());
    }
    for at in local_entries(&method) {
        method[at + 8..at + 10].copy_from_slice(&12u16.to_le_bytes());
    }
    c.file("npz-bzip2-members", "npz", &method, Invalid("npz"));
    let mut crc = stored.clone();
    let last = crc.len() / 3;
    crc[last] ^= 0x55;
    c.file("npz-stored-byte-flipped", "npz", &crc, Either);
    for (i, frac) in [
        0.0, 0.001, 0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 0.95, 0.99,
    ]
    .iter()
    .enumerate()
    {
        let cut = ((deflated.len() as f64) * frac) as usize;
        c.file(
            &format!("npz-truncated-{i}"),
            "npz",
            &deflated[..cut],
            Invalid("npz"),
        );
    }
    c.file(
        "npz-truncated-by-one-byte",
        "npz",
        &deflated[..deflated.len() - 1],
        Invalid("npz"),
    );
    c.file("npz-empty-file", "npz", b"", Invalid("npz"));
    c.file(
        "npz-text",
        "npz",
        b"observations,actions\n1,2\n",
        Invalid("npz"),
    );
    let mut rng = rand_pcg::Pcg64::seed_from_u64(36);
    let noise: Vec<u8> = (0..4096).map(|_| rng.random()).collect();
    c.file("npz-random-bytes", "npz", &noise, Invalid("npz"));
    let mut fake = aeirl_core::hdf5::SIGNATURE.to_vec();
    fake.extend(&noise[..512]);
    c.file("hdf5-signature-then-noise", "h5", &fake, Invalid("HDF5"));
    for i in 0..30 {
        let mut bytes = if i % 2 == 0 {
            stored.clone()
        } else {
            deflated.clone()
        };
        for _ in 0..1 + i % 3 {
            let at = rng.random_range(0..bytes.len());
            bytes[at] = rng.random();
        }
        c.file(&format!("npz-mutated-{i}"), "npz", &bytes, Either);
    }
}

/// A D4RL-layout file's datasets.
struct D4rl {
    n: usize,
    obs: Vec<f64>,
    next: Option<Vec<f64>>,
    actions: Vec<f32>,
    rewards: Vec<f32>,
    terminals: Vec<u8>,
    timeouts: Vec<u8>,
    /// How the flags are stored.
    flags: &'static str,
    compressed: bool,
}

impl D4rl {
    fn from(d: &Dataset) -> Self {
        Self {
            n: d.len(),
            obs: d.observations.iter().map(|&x| x as f64).collect(),
            next: Some(d.next_observations.iter().map(|&x| x as f64).collect()),
            actions: d.actions.clone(),
            rewards: d.rewards.clone(),
            terminals: d.terminals.iter().map(|&b| b as u8).collect(),
            timeouts: d.timeouts.iter().map(|&b| b as u8).collect(),
            flags: "bool",
            compressed: false,
        }
    }

    fn bytes(&self, tweak: impl FnOnce(&mut FileBuilder)) -> Vec<u8> {
        let mut b = FileBuilder::new();
        let boolean = EnumTypeBuilder::with_base(make_i8_type())
            .value("FALSE", 0)
            .value("TRUE", 1)
            .build()
            .unwrap();
        let rows = |len: usize, cols: usize| vec![(len / cols) as u64, cols as u64];
        let compressed = self.compressed;
        let chunk = |ds: &mut hdf5_pure::DatasetBuilder, shape: &[u64]| {
            if compressed {
                let mut c = shape.to_vec();
                c[0] = c[0].clamp(1, 4);
                ds.with_chunks(&c).with_deflate(6);
            }
        };
        let s = rows(self.obs.len(), 3);
        chunk(
            b.create_dataset("observations")
                .with_f64_data(&self.obs)
                .with_shape(&s),
            &s,
        );
        if let Some(next) = &self.next {
            let s = rows(next.len(), 3);
            chunk(
                b.create_dataset("next_observations")
                    .with_f64_data(next)
                    .with_shape(&s),
                &s,
            );
        }
        // No actions: a state-only file.
        if !self.actions.is_empty() {
            let s = rows(self.actions.len(), 2);
            chunk(
                b.create_dataset("actions")
                    .with_f32_data(&self.actions)
                    .with_shape(&s),
                &s,
            );
        }
        let s = [self.rewards.len() as u64];
        chunk(b.create_dataset("rewards").with_f32_data(&self.rewards), &s);
        for (key, v) in [("terminals", &self.terminals), ("timeouts", &self.timeouts)] {
            let ds = b.create_dataset(key);
            match self.flags {
                "bool" => {
                    ds.with_enum_u8_data(boolean.clone(), v);
                }
                "u8" => {
                    ds.with_u8_data(v);
                }
                "i64" => {
                    ds.with_i64_data(&v.iter().map(|&x| x as i64).collect::<Vec<_>>());
                }
                "f32" => {
                    ds.with_f32_data(&v.iter().map(|&x| x as f32).collect::<Vec<_>>());
                }
                _ => unreachable!(),
            }
        }
        tweak(&mut b);
        b.finish().unwrap()
    }
}

fn d4rl_cases(c: &mut Corpus) {
    use Expect::*;
    let d = base();
    let base = D4rl::from(&d);
    let n = base.n;
    let none = |_: &mut FileBuilder| {};
    c.file("d4rl-base", "hdf5", &base.bytes(none), Valid);
    for flags in ["u8", "i64", "f32"] {
        let v = D4rl {
            flags,
            ..D4rl::from(&d)
        };
        c.file(
            &format!("d4rl-flags-{flags}"),
            "hdf5",
            &v.bytes(none),
            Valid,
        );
    }
    let v = D4rl {
        next: None,
        ..D4rl::from(&d)
    };
    c.file(
        "d4rl-without-next-observations",
        "hdf5",
        &v.bytes(none),
        Valid,
    );
    let v = D4rl {
        compressed: true,
        ..D4rl::from(&d)
    };
    c.file("d4rl-chunked-deflated", "hdf5", &v.bytes(none), Valid);
    let v = D4rl {
        actions: Vec::new(),
        ..D4rl::from(&d)
    };
    c.file(
        "d4rl-without-actions-states-only",
        "hdf5",
        &v.bytes(none),
        Valid,
    );
    c.file(
        "d4rl-extra-datasets",
        "hdf5",
        &base.bytes(|b| {
            b.create_dataset("qpos_unused").with_f64_data(&[1.0, 2.0]);
            b.create_dataset("extra").with_f64_data(&[1.0]);
        }),
        Valid,
    );

    // Mis-shaped.
    let mut v = D4rl::from(&d);
    v.next.as_mut().unwrap().truncate((n - 1) * 3);
    c.file(
        "d4rl-next-observations-one-row-short",
        "hdf5",
        &v.bytes(none),
        Invalid("next_observations"),
    );
    c.file(
        "d4rl-next-observations-wrong-width",
        "hdf5",
        &D4rl {
            next: None,
            ..D4rl::from(&d)
        }
        .bytes(|b| {
            b.create_dataset("next_observations")
                .with_f64_data(&vec![0.0; n * 4])
                .with_shape(&[n as u64, 4]);
        }),
        Invalid("next_observations"),
    );
    let mut v = D4rl::from(&d);
    v.actions.truncate((n - 1) * 2);
    c.file(
        "d4rl-actions-one-row-short",
        "hdf5",
        &v.bytes(none),
        Invalid("actions"),
    );
    let mut v = D4rl::from(&d);
    v.rewards.pop();
    c.file(
        "d4rl-rewards-one-row-short",
        "hdf5",
        &v.bytes(none),
        Invalid("rewards"),
    );
    let mut v = D4rl::from(&d);
    v.terminals.pop();
    c.file(
        "d4rl-terminals-one-row-short",
        "hdf5",
        &v.bytes(none),
        Invalid("terminals"),
    );
    let mut v = D4rl::from(&d);
    v.timeouts.truncate(n / 4);
    c.file(
        "d4rl-timeouts-a-quarter",
        "hdf5",
        &v.bytes(none),
        Invalid("timeouts"),
    );
    // Float flags a quarter as long: as many bytes as the rows, but a quarter of the values.
    let mut v = D4rl {
        flags: "f32",
        ..D4rl::from(&d)
    };
    v.terminals.truncate(n / 4);
    c.file(
        "d4rl-float-flags-a-quarter",
        "hdf5",
        &v.bytes(none),
        Invalid("terminals"),
    );
    // Flags that are numbers other than 0 and 1.
    for (label, value) in [("half", 0.5f64), ("seven", 7.0)] {
        let mut b = FileBuilder::new();
        b.create_dataset("observations")
            .with_f64_data(&base.obs)
            .with_shape(&[n as u64, 3]);
        b.create_dataset("actions")
            .with_f32_data(&base.actions)
            .with_shape(&[n as u64, 2]);
        b.create_dataset("rewards").with_f32_data(&base.rewards);
        let mut flags: Vec<f64> = base.terminals.iter().map(|&x| x as f64).collect();
        flags[3] = value;
        if label == "half" {
            b.create_dataset("terminals").with_f64_data(&flags);
        } else {
            b.create_dataset("terminals")
                .with_i64_data(&flags.iter().map(|&x| x as i64).collect::<Vec<_>>());
        }
        b.create_dataset("timeouts").with_u8_data(&base.timeouts);
        c.file(
            &format!("d4rl-flag-{label}"),
            "hdf5",
            &b.finish().unwrap(),
            Invalid("a flag is"),
        );
    }
    for (key, drop) in [
        ("actions", 0),
        ("rewards", 1),
        ("terminals", 2),
        ("timeouts", 3),
    ] {
        let mut b = FileBuilder::new();
        let obs = &base.obs;
        b.create_dataset("observations")
            .with_f64_data(obs)
            .with_shape(&[n as u64, 3]);
        if drop != 0 {
            b.create_dataset("actions")
                .with_f32_data(&base.actions)
                .with_shape(&[n as u64, 2]);
        }
        if drop != 1 {
            b.create_dataset("rewards").with_f32_data(&base.rewards);
        }
        if drop != 2 {
            b.create_dataset("terminals").with_u8_data(&base.terminals);
        }
        if drop != 3 {
            b.create_dataset("timeouts").with_u8_data(&base.timeouts);
        }
        let msg: &'static str = Box::leak(format!("`{key}`").into_boxed_str());
        // Without actions, a state-only file.
        let expect = if key == "actions" {
            Valid
        } else {
            Invalid(msg)
        };
        c.file(
            &format!("d4rl-missing-{key}"),
            "hdf5",
            &b.finish().unwrap(),
            expect,
        );
    }
    // Sizes that lie: one dimension rewritten to a billion or more (and the object headers'
    // checksums recomputed, as a hand-edited file would have them).
    for (label, len, to) in [
        ("rewards-claims-1e9", 1237u64, 1_000_000_000u64),
        ("terminals-claims-1e11", 1239, 100_000_000_000),
        ("observations-claims-1e15-rows", 1241, 1_000_000_000_000_000),
    ] {
        let mut v = D4rl::from(&d);
        match label {
            l if l.starts_with("rewards") => v.rewards = vec![0.5; len as usize],
            l if l.starts_with("terminals") => v.terminals = vec![0; len as usize],
            _ => {
                v.obs = vec![0.5; len as usize * 3];
                v.next = None;
            }
        }
        let mut bytes = v.bytes(none);
        assert!(
            patch_dimension(&mut bytes, len, to) >= 1,
            "{label}: the dimension is in the file"
        );
        c.file(
            &format!("d4rl-{label}"),
            "hdf5",
            &bytes,
            Invalid("cannot hold"),
        );
    }
    let mut v = D4rl::from(&d);
    v.obs[4] = f64::NAN;
    c.file(
        "d4rl-observations-nan",
        "hdf5",
        &v.bytes(none),
        Invalid("non-finite"),
    );
    let mut v = D4rl::from(&d);
    v.obs[5] = 1e39;
    c.file(
        "d4rl-observations-beyond-float32",
        "hdf5",
        &v.bytes(none),
        Invalid("non-finite"),
    );
    let mut v = D4rl::from(&d);
    v.terminals[1] = 2;
    c.file(
        "d4rl-terminals-two",
        "hdf5",
        &v.bytes(none),
        Invalid("a flag is"),
    );
    let mut b = FileBuilder::new();
    b.create_dataset("observations")
        .with_f64_data(&base.obs)
        .with_shape(&[n as u64, 3]);
    b.create_dataset("actions")
        .with_f32_data(&base.actions)
        .with_shape(&[n as u64, 2]);
    b.create_dataset("rewards")
        .with_f32_data(&base.rewards)
        .with_shape(&[n as u64, 1]);
    b.create_dataset("terminals").with_u8_data(&base.terminals);
    b.create_dataset("timeouts").with_u8_data(&base.timeouts);
    c.file(
        "d4rl-rewards-2d",
        "hdf5",
        &b.finish().unwrap(),
        Invalid("rewards"),
    );
    let mut b = FileBuilder::new();
    b.create_dataset("observations")
        .with_f64_data(&base.obs)
        .with_shape(&[n as u64, 3, 1]);
    c.file(
        "d4rl-observations-3d",
        "hdf5",
        &b.finish().unwrap(),
        Invalid("observations"),
    );
    let mut b = FileBuilder::new();
    b.create_dataset("observations")
        .with_f64_data(&base.obs)
        .with_shape(&[n as u64, 3]);
    b.create_dataset("actions")
        .with_f32_data(&base.actions)
        .with_shape(&[n as u64, 2]);
    b.create_dataset("rewards")
        .with_strings(&vec!["x"; n])
        .unwrap();
    b.create_dataset("terminals").with_u8_data(&base.terminals);
    b.create_dataset("timeouts").with_u8_data(&base.timeouts);
    c.file(
        "d4rl-rewards-strings",
        "hdf5",
        &b.finish().unwrap(),
        Invalid("rewards"),
    );
    let mut b = FileBuilder::new();
    b.create_dataset("observations")
        .with_f64_data(&base.obs)
        .with_shape(&[n as u64, 3]);
    b.create_dataset("actions")
        .with_f32_data(&base.actions)
        .with_shape(&[n as u64, 2]);
    b.create_dataset("rewards").with_f32_data(&base.rewards);
    b.create_dataset("terminals")
        .with_strings(&vec!["no"; n])
        .unwrap();
    b.create_dataset("timeouts").with_u8_data(&base.timeouts);
    c.file(
        "d4rl-terminals-strings",
        "hdf5",
        &b.finish().unwrap(),
        Invalid("terminals"),
    );

    let good = base.bytes(none);
    for (i, frac) in [0.0, 0.01, 0.1, 0.25, 0.5, 0.75, 0.9, 0.99]
        .iter()
        .enumerate()
    {
        let cut = ((good.len() as f64) * frac) as usize;
        let expect = if cut < 8 { Invalid("npz") } else { Invalid("") };
        c.file(&format!("d4rl-truncated-{i}"), "hdf5", &good[..cut], expect);
    }
    let mut rng = rand_pcg::Pcg64::seed_from_u64(37);
    for i in 0..30 {
        let mut bytes = good.clone();
        for _ in 0..1 + i % 3 {
            let at = rng.random_range(8..bytes.len());
            bytes[at] = rng.random();
        }
        c.file(&format!("d4rl-mutated-{i}"), "hdf5", &bytes, Either);
    }
}

/// A Minari file's episodes from their parts.
#[derive(Clone)]
struct Episode {
    name: String,
    obs: Vec<f64>,
    obs_dim: usize,
    actions: Vec<f32>,
    rewards: Vec<f64>,
    terminations: Vec<u8>,
    truncations: Vec<u8>,
}

fn episodes(d: &Dataset) -> Vec<Episode> {
    d.episodes()
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let mut obs: Vec<f64> = d.observations[s.start * 3..s.end * 3]
                .iter()
                .map(|&x| x as f64)
                .collect();
            obs.extend(
                d.next_observations[(s.end - 1) * 3..s.end * 3]
                    .iter()
                    .map(|&x| x as f64),
            );
            let mut trunc: Vec<u8> = d.timeouts[s.start..s.end]
                .iter()
                .map(|&b| b as u8)
                .collect();
            if !d.terminals[s.end - 1] {
                *trunc.last_mut().unwrap() = 1;
            }
            Episode {
                name: format!("episode_{i}"),
                obs,
                obs_dim: 3,
                actions: d.actions[s.start * 2..s.end * 2].to_vec(),
                rewards: d.rewards[s.start..s.end]
                    .iter()
                    .map(|&r| r as f64)
                    .collect(),
                terminations: d.terminals[s.start..s.end]
                    .iter()
                    .map(|&b| b as u8)
                    .collect(),
                truncations: trunc,
            }
        })
        .collect()
}

fn minari_bytes(eps: &[Episode], env_spec: Option<&str>) -> Vec<u8> {
    let boolean = EnumTypeBuilder::with_base(make_i8_type())
        .value("FALSE", 0)
        .value("TRUE", 1)
        .build()
        .unwrap();
    let mut b = FileBuilder::new();
    for e in eps {
        let mut g = b.create_group(&e.name);
        let t = e.actions.len() / 2;
        g.create_dataset("observations")
            .with_f64_data(&e.obs)
            .with_shape(&[(e.obs.len() / e.obs_dim) as u64, e.obs_dim as u64]);
        g.create_dataset("actions")
            .with_f32_data(&e.actions)
            .with_shape(&[t as u64, 2]);
        g.create_dataset("rewards").with_f64_data(&e.rewards);
        g.create_dataset("terminations")
            .with_enum_u8_data(boolean.clone(), &e.terminations);
        g.create_dataset("truncations")
            .with_enum_u8_data(boolean.clone(), &e.truncations);
        b.add_group(g.finish());
    }
    if let Some(spec) = env_spec {
        b.set_attr("env_spec", AttrValue::String(spec.to_string()));
    }
    b.finish().unwrap()
}

fn minari_cases(c: &mut Corpus) {
    use Expect::*;
    let d = base();
    let eps = episodes(&d);
    let spec = r#"{"id": "Crafted-v0", "max_episode_steps": 5}"#;
    c.file(
        "minari-base",
        "hdf5",
        &minari_bytes(&eps, Some(spec)),
        Valid,
    );
    c.file(
        "minari-without-env-spec",
        "hdf5",
        &minari_bytes(&eps, None),
        Valid,
    );
    // As a folder, the task in metadata.json beside the file.
    let folder = |c: &mut Corpus, name: &str, bytes: &[u8], meta: Option<&str>, expect: Expect| {
        let dir = c.dir.join(format!("{:03}-{name}", c.cases.len()));
        std::fs::create_dir_all(dir.join("data")).unwrap();
        std::fs::write(dir.join("data/main_data.hdf5"), bytes).unwrap();
        if let Some(meta) = meta {
            std::fs::write(dir.join("data/metadata.json"), meta).unwrap();
        }
        c.path(name, dir, expect);
    };
    let plain = minari_bytes(&eps, None);
    let meta = serde_json::json!({"env_spec": spec}).to_string();
    folder(c, "minari-folder", &plain, Some(&meta), Valid);
    folder(
        c,
        "minari-folder-broken-metadata",
        &plain,
        Some("{\"env_spec\": "),
        Invalid("metadata.json"),
    );
    folder(
        c,
        "minari-folder-env-spec-not-a-string",
        &plain,
        Some("{\"env_spec\": 5}"),
        Invalid("env_spec"),
    );
    c.file(
        "minari-env-spec-not-json",
        "hdf5",
        &minari_bytes(&eps, Some("{id: ")),
        Invalid("env_spec"),
    );
    c.file(
        "minari-env-spec-without-id",
        "hdf5",
        &minari_bytes(&eps, Some("{}")),
        Invalid("id"),
    );
    let mut v = eps.clone();
    v[1].name = "episode_x".into();
    c.file(
        "minari-episode-id-not-a-number",
        "hdf5",
        &minari_bytes(&v, None),
        Invalid("episode_x"),
    );
    let mut v = eps.clone();
    let len = v[0].obs.len();
    v[0].obs.truncate(len - 3);
    c.file(
        "minari-observations-not-t-plus-one",
        "hdf5",
        &minari_bytes(&v, None),
        Invalid("T + 1"),
    );
    let mut v = eps.clone();
    v[2].obs = vec![0.0; (v[2].actions.len() / 2 + 1) * 4];
    v[2].obs_dim = 4;
    c.file(
        "minari-episodes-of-other-widths",
        "hdf5",
        &minari_bytes(&v, None),
        Invalid("other observation"),
    );
    let mut v = eps.clone();
    v[0].terminations[0] = 2;
    c.file(
        "minari-termination-two",
        "hdf5",
        &minari_bytes(&v, None),
        Invalid("a flag is"),
    );
    let mut v = eps.clone();
    v[1].rewards.pop();
    c.file(
        "minari-rewards-short",
        "hdf5",
        &minari_bytes(&v, None),
        Invalid("rewards"),
    );
    let mut v = eps.clone();
    v[1].truncations.pop();
    c.file(
        "minari-truncations-short",
        "hdf5",
        &minari_bytes(&v, None),
        Invalid("truncations"),
    );
    let mut v = eps.clone();
    v[0].obs[2] = f64::INFINITY;
    c.file(
        "minari-observations-inf",
        "hdf5",
        &minari_bytes(&v, None),
        Invalid("non-finite"),
    );
    let mut v = eps.clone();
    v[0].rewards = vec![0.25; 1243];
    let mut bytes = minari_bytes(&v, None);
    assert!(patch_dimension(&mut bytes, 1243, 1_000_000_000_000) >= 1);
    c.file(
        "minari-rewards-claims-1e12",
        "hdf5",
        &bytes,
        Invalid("cannot hold"),
    );
    let mut b = FileBuilder::new();
    let mut g = b.create_group("notes");
    g.create_dataset("x").with_f64_data(&[1.0]);
    b.add_group(g.finish());
    c.file(
        "hdf5-neither-layout",
        "hdf5",
        &b.finish().unwrap(),
        Invalid("neither a D4RL file"),
    );
    let mut b = FileBuilder::new();
    let mut g = b.create_group("episode_0");
    g.create_dataset("observations")
        .with_f64_data(&eps[0].obs)
        .with_shape(&[6, 3]);
    b.add_group(g.finish());
    c.file(
        "minari-episode-without-actions",
        "hdf5",
        &b.finish().unwrap(),
        Invalid("actions"),
    );
    // Many episodes (read in linear time).
    let many: Vec<Episode> = (0..2000)
        .map(|i| Episode {
            name: format!("episode_{i}"),
            ..eps[0].clone()
        })
        .collect();
    c.file(
        "minari-2000-episodes",
        "hdf5",
        &minari_bytes(&many, None),
        Valid,
    );
}

fn special_paths(c: &mut Corpus) {
    use Expect::*;
    let dir = c.dir.clone();
    c.path(
        "missing-file",
        dir.join("no-such-file.npz"),
        Invalid("no-such-file"),
    );
    let empty = dir.join("empty-folder");
    std::fs::create_dir_all(&empty).unwrap();
    c.path(
        "empty-folder",
        empty,
        Invalid("not a Minari dataset folder"),
    );
    let nested = dir.join("data-is-a-folder");
    std::fs::create_dir_all(nested.join("data/main_data.hdf5")).unwrap();
    c.path(
        "main-data-is-a-folder",
        nested,
        Invalid("not a Minari dataset folder"),
    );
    c.path("dev-null", PathBuf::from("/dev/null"), Invalid("npz"));
    let looped = dir.join("loop.npz");
    let _ = std::os::unix::fs::symlink(&looped, &looped);
    c.path("symlink-loop", looped, Invalid("loop.npz"));
    let folder_npz = dir.join("folder.npz");
    std::fs::create_dir_all(&folder_npz).unwrap();
    c.path(
        "folder-named-npz",
        folder_npz,
        Invalid("not a Minari dataset folder"),
    );
}
