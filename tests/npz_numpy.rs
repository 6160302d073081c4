//! The `.npz` codec against numpy itself (pinned, in a venv): archives written by
//! `np.savez_compressed` and `np.savez` in every dtype layout datasets arrive in (either byte
//! order, Fortran order, narrow integers, strings) read back as numpy holds them, and an archive
//! we write loads in numpy with the same values and dtypes.

mod common;
use aeirl_core::npz::{Array, Arrays, Data, read_npz, write_npz};
use common::python_venv;
use std::process::Command;

/// The arrays the Python side writes, as we expect to read them (C order, widened integers).
fn expected() -> Arrays {
    let mut a = Arrays::new();
    let grid: Vec<f64> = (0..6).map(|i| i as f64 * 0.5 - 1.0).collect();
    a.insert("f8".into(), Array::f64(vec![2, 3], grid.clone()));
    a.insert("f8_big_endian".into(), Array::f64(vec![2, 3], grid.clone()));
    a.insert("f8_fortran".into(), Array::f64(vec![2, 3], grid));
    let cube: Vec<f32> = (0..24).map(|i| i as f32 * 0.25).collect();
    a.insert("f4_fortran_3d".into(), Array::f32(vec![2, 3, 4], cube));
    a.insert(
        "i2".into(),
        Array::new(vec![3], Data::I32(vec![-300, 0, 7])),
    );
    a.insert("u1".into(), Array::new(vec![2], Data::U8(vec![0, 255])));
    a.insert("i8_scalar".into(), Array::scalar_i64(-42));
    a.insert("b1".into(), Array::bool(vec![3], vec![true, false, true]));
    a.insert("name".into(), Array::string("Hopper-v5 ✓"));
    a
}

const WRITE: &str = r#"
import sys, numpy as np
grid = np.arange(6, dtype=np.float64).reshape(2, 3) * 0.5 - 1.0
arrays = dict(
    f8=grid,
    f8_big_endian=grid.astype('>f8'),
    f8_fortran=np.asfortranarray(grid),
    f4_fortran_3d=np.asfortranarray((np.arange(24, dtype=np.float32) * 0.25).reshape(2, 3, 4)),
    i2=np.array([-300, 0, 7], dtype=np.int16),
    u1=np.array([0, 255], dtype=np.uint8),
    i8_scalar=np.array(-42, dtype=np.int64),
    b1=np.array([True, False, True]),
    name=np.array('Hopper-v5 ✓'),
)
assert not arrays['f8_fortran'].flags.c_contiguous
np.savez_compressed(sys.argv[1], **arrays)
np.savez(sys.argv[2], **arrays)
"#;

const CHECK: &str = r#"
import sys, numpy as np
z = np.load(sys.argv[1])
assert z['obs'].dtype == np.float32 and z['obs'].shape == (2, 3), z['obs']
assert (z['obs'] == np.arange(6, dtype=np.float32).reshape(2, 3) / 4).all()
assert z['done'].dtype == np.bool_ and z['done'].tolist() == [False, True]
assert z['ids'].dtype == np.int32 and z['ids'].tolist() == [5, -5]
assert z['seed'].dtype == np.int64 and z['seed'].shape == () and int(z['seed']) == 7
assert str(z['env']) == 'Walker2d-v5', z['env']
assert z['empty'].shape == (0, 4)
print('ok')
"#;

#[test]
fn numpy_archives_read_and_ours_load_in_numpy() {
    let python = python_venv("numpy", &["numpy==2.2.6"]);
    let dir = tempfile::tempdir().unwrap();
    let (compressed, stored) = (dir.path().join("c.npz"), dir.path().join("s.npz"));
    let o = Command::new(&python)
        .args(["-c", WRITE])
        .args([&compressed, &stored])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for file in [&compressed, &stored] {
        let ours = read_npz(file).unwrap();
        assert_eq!(ours, expected(), "{}", file.display());
    }

    let mut mine = Arrays::new();
    let obs: Vec<f32> = (0..6).map(|i| i as f32 / 4.0).collect();
    mine.insert("obs".into(), Array::f32(vec![2, 3], obs));
    mine.insert("done".into(), Array::bool(vec![2], vec![false, true]));
    mine.insert("ids".into(), Array::new(vec![2], Data::I32(vec![5, -5])));
    mine.insert("seed".into(), Array::scalar_i64(7));
    mine.insert("env".into(), Array::string("Walker2d-v5"));
    mine.insert("empty".into(), Array::f64(vec![0, 4], vec![]));
    let file = dir.path().join("ours.npz");
    write_npz(&file, &mine).unwrap();
    let o = Command::new(&python)
        .args(["-c", CHECK])
        .arg(&file)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(String::from_utf8_lossy(&o.stdout).trim(), "ok");
    assert_eq!(read_npz(&file).unwrap(), mine);
}

#[test]
fn a_pickled_or_unknown_dtype_is_refused_by_name() {
    let python = python_venv("numpy", &["numpy==2.2.6"]);
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("bad.npz");
    let o = Command::new(&python)
        .args([
            "-c",
            "import sys, numpy as np; np.savez(sys.argv[1], c=np.array([1+2j]))",
        ])
        .arg(&file)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let err = format!("{:#}", read_npz(&file).unwrap_err());
    assert!(
        err.contains("array `c`") && err.contains("unsupported dtype <c16"),
        "{err}"
    );
}
