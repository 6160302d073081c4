//! Provides MuJoCo 3.17.0 and Gymnasium 1.4.0's task models with no manual step.
//!
//! * `libmujoco.so.3.17.0` comes from the PyPI wheel `mujoco==3.17.0` (pinned by sha256). It is copied
//!   next to the build's binaries (`target/<profile>/`), where the rpath `$ORIGIN:$ORIGIN/..` set in
//!   `.cargo/config.toml` finds it at run time, and linked from a `libmujoco.so` link in `OUT_DIR`.
//! * The task XML files come from the PyPI wheel `gymnasium==1.4.0` (pinned by sha256), extracted into
//!   `OUT_DIR/assets/` and embedded in the plugin with `include_str!`.
//!
//! Offline: `AEIRL_MUJOCO_WHEEL` names a local mujoco wheel (or a folder holding `libmujoco.so.3.17.0`),
//! `AEIRL_GYMNASIUM_WHEEL` a local gymnasium wheel (or a folder holding the task XML files). Otherwise the
//! wheels are fetched with `python3 -m pip download` (`AEIRL_PYTHON` overrides the interpreter).

use sha2::{Digest, Sha256};
use std::env;
use std::fs;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::Command;

const MUJOCO_LIB: &str = "libmujoco.so.3.17.0";

struct Wheel {
    requirement: &'static str,
    file: &'static str,
    sha256: &'static str,
    env_var: &'static str,
}

const MUJOCO_WHEEL: Wheel = Wheel {
    requirement: "mujoco==3.17.0",
    file: "mujoco-3.17.0-cp311-cp311-manylinux_2_27_x86_64.manylinux_2_28_x86_64.whl",
    sha256: "d66928d86a2d1b601bbaa4dc11db50214d17d5301bb8afd84721313b67ff0874",
    env_var: "AEIRL_MUJOCO_WHEEL",
};

const GYMNASIUM_WHEEL: Wheel = Wheel {
    requirement: "gymnasium==1.4.0",
    file: "gymnasium-1.4.0-py3-none-any.whl",
    sha256: "1cb947c59e7c72d8eabb2c2274c00cd20948e69f8452a9ef4092223be24fdf0e",
    env_var: "AEIRL_GYMNASIUM_WHEEL",
};

/// The Gymnasium model files the tasks load.
const TASK_XMLS: [&str; 7] = [
    "hopper.xml",
    "walker2d_v5.xml",
    "half_cheetah.xml",
    "swimmer.xml",
    "ant.xml",
    "humanoid.xml",
    "inverted_pendulum.xml",
];

fn main() {
    for var in [
        MUJOCO_WHEEL.env_var,
        GYMNASIUM_WHEEL.env_var,
        "AEIRL_PYTHON",
    ] {
        println!("cargo::rerun-if-env-changed={var}");
    }
    println!("cargo::rerun-if-changed=build.rs");
    if let Err(message) = run() {
        // A build script's panic prints a backtrace; a plain message and exit code read better.
        eprintln!("error: {message}");
        std::process::exit(1);
    }
}

fn run() -> Result<(), String> {
    let out_dir = PathBuf::from(env::var("OUT_DIR").map_err(|e| e.to_string())?);
    // OUT_DIR = <target>/<profile>/build/<pkg>-<hash>/out
    let profile_dir = out_dir
        .ancestors()
        .nth(3)
        .ok_or("unexpected OUT_DIR layout")?
        .to_path_buf();

    let lib = mujoco_library(&out_dir)?;
    install_library(&lib, &out_dir, &profile_dir)?;
    extract_assets(&out_dir)?;
    Ok(())
}

/// Finds `libmujoco.so.3.17.0`: in a folder named by the env var, or inside a (local or fetched) wheel.
fn mujoco_library(out_dir: &Path) -> Result<PathBuf, String> {
    if let Some(dir) = local_folder(&MUJOCO_WHEEL) {
        let lib = dir.join(MUJOCO_LIB);
        return if lib.is_file() {
            Ok(lib)
        } else {
            Err(format!(
                "{} names the folder {} but it holds no {MUJOCO_LIB}",
                MUJOCO_WHEEL.env_var,
                dir.display()
            ))
        };
    }
    let extracted = out_dir.join("mujoco-lib").join(MUJOCO_LIB);
    if !extracted.is_file() {
        let wheel = wheel_file(&MUJOCO_WHEEL, out_dir)?;
        let bytes = read_zip_member(&wheel, &format!("mujoco/{MUJOCO_LIB}"))?;
        write_atomically(&extracted, &bytes)?;
    }
    Ok(extracted)
}

/// Copies the library next to the binaries and emits the link instructions.
fn install_library(lib: &Path, out_dir: &Path, profile_dir: &Path) -> Result<(), String> {
    let runtime_copy = profile_dir.join(MUJOCO_LIB);
    let same = fs::metadata(&runtime_copy)
        .ok()
        .zip(fs::metadata(lib).ok())
        .is_some_and(|(a, b)| a.len() == b.len());
    if !same {
        let bytes = fs::read(lib).map_err(|e| format!("reading {}: {e}", lib.display()))?;
        write_atomically(&runtime_copy, &bytes)?;
    }
    let link_dir = out_dir.join("link");
    fs::create_dir_all(&link_dir).map_err(|e| e.to_string())?;
    let link = link_dir.join("libmujoco.so");
    let _ = fs::remove_file(&link);
    std::os::unix::fs::symlink(&runtime_copy, &link)
        .map_err(|e| format!("creating {}: {e}", link.display()))?;

    println!("cargo::rustc-link-search=native={}", link_dir.display());
    println!("cargo::rustc-link-lib=dylib=mujoco");
    // This package's own tests and examples; the workspace's other binaries get the same rpath from
    // .cargo/config.toml.
    println!("cargo::rustc-link-arg=-Wl,-rpath,{}", profile_dir.display());
    println!("cargo::metadata=lib_dir={}", profile_dir.display());
    Ok(())
}

fn extract_assets(out_dir: &Path) -> Result<(), String> {
    let assets = out_dir.join("assets");
    if let Some(dir) = local_folder(&GYMNASIUM_WHEEL) {
        for xml in TASK_XMLS {
            let src = dir.join(xml);
            let bytes = fs::read(&src).map_err(|e| {
                format!(
                    "{} names the folder {} but reading {xml} failed: {e}",
                    GYMNASIUM_WHEEL.env_var,
                    dir.display()
                )
            })?;
            write_atomically(&assets.join(xml), &bytes)?;
        }
        return Ok(());
    }
    if TASK_XMLS.iter().all(|xml| assets.join(xml).is_file()) {
        return Ok(());
    }
    let wheel = wheel_file(&GYMNASIUM_WHEEL, out_dir)?;
    for xml in TASK_XMLS {
        let bytes = read_zip_member(&wheel, &format!("gymnasium/envs/mujoco/assets/{xml}"))?;
        write_atomically(&assets.join(xml), &bytes)?;
    }
    Ok(())
}

/// The env var's value when it names a folder (rather than a wheel file).
fn local_folder(wheel: &Wheel) -> Option<PathBuf> {
    let path = PathBuf::from(env::var_os(wheel.env_var)?);
    path.is_dir()
        .then_some(path.clone())
        .filter(|p| !p.join(wheel.file).is_file())
}

/// A verified copy of the wheel: from the env var (a wheel file or a folder holding it), the cache in
/// `OUT_DIR`, or `pip download`.
fn wheel_file(wheel: &Wheel, out_dir: &Path) -> Result<PathBuf, String> {
    if let Some(given) = env::var_os(wheel.env_var).map(PathBuf::from) {
        let file = if given.is_dir() {
            given.join(wheel.file)
        } else {
            given
        };
        println!("cargo::rerun-if-changed={}", file.display());
        verify(&file, wheel)?;
        return Ok(file);
    }
    let cache = out_dir.join("wheels");
    let file = cache.join(wheel.file);
    if verify(&file, wheel).is_ok() {
        return Ok(file);
    }
    let python = env::var("AEIRL_PYTHON").unwrap_or_else(|_| "python3".into());
    let status = Command::new(&python)
        .args(["-m", "pip", "download", "--no-deps", "--only-binary=:all:"])
        .args([
            "--platform",
            "manylinux_2_28_x86_64",
            "--python-version",
            "3.11",
        ])
        .args(["--implementation", "cp", "--abi", "cp311", "--abi", "none"])
        .arg("-d")
        .arg(&cache)
        .arg(wheel.requirement)
        .status();
    match status {
        Ok(s) if s.success() => {}
        Ok(s) => {
            return Err(format!(
                "`{python} -m pip download {}` failed ({s}). With no network, download {} elsewhere and \
                 set {} to its path (or to a folder holding it).",
                wheel.requirement, wheel.file, wheel.env_var
            ));
        }
        Err(e) => {
            return Err(format!(
                "could not run `{python}` to fetch {} ({e}). Install python3 with pip, or set {} to a \
                 local copy of {}.",
                wheel.requirement, wheel.env_var, wheel.file
            ));
        }
    }
    verify(&file, wheel)?;
    Ok(file)
}

fn verify(file: &Path, wheel: &Wheel) -> Result<(), String> {
    let bytes = fs::read(file).map_err(|e| format!("reading {}: {e}", file.display()))?;
    let digest: String = Sha256::digest(&bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect();
    if digest == wheel.sha256 {
        Ok(())
    } else {
        Err(format!(
            "{} has sha256 {digest}, expected {} ({})",
            file.display(),
            wheel.sha256,
            wheel.requirement
        ))
    }
}

fn read_zip_member(archive: &Path, member: &str) -> Result<Vec<u8>, String> {
    let file =
        fs::File::open(archive).map_err(|e| format!("opening {}: {e}", archive.display()))?;
    let mut zip =
        zip::ZipArchive::new(file).map_err(|e| format!("reading {}: {e}", archive.display()))?;
    let mut entry = zip
        .by_name(member)
        .map_err(|e| format!("{member} in {}: {e}", archive.display()))?;
    let mut bytes = Vec::new();
    entry
        .read_to_end(&mut bytes)
        .map_err(|e| format!("extracting {member}: {e}"))?;
    Ok(bytes)
}

fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), String> {
    let parent = path.parent().ok_or("path without parent")?;
    fs::create_dir_all(parent).map_err(|e| format!("creating {}: {e}", parent.display()))?;
    let tmp = path.with_extension(format!("tmp{}", std::process::id()));
    fs::write(&tmp, bytes).map_err(|e| format!("writing {}: {e}", tmp.display()))?;
    fs::rename(&tmp, path).map_err(|e| format!("renaming to {}: {e}", path.display()))
}
