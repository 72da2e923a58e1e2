//! The committed C header `include/urvm.h` is exactly what cbindgen makes of
//! `src/ffi/` now. Regenerate it with `UPDATE_HEADER=1 cargo test --release
//! --test header`.

use std::path::Path;

fn generate() -> String {
    let root = env!("CARGO_MANIFEST_DIR");
    let config = cbindgen::Config::from_file(Path::new(root).join("cbindgen.toml"))
        .expect("read cbindgen.toml");
    let mut out = Vec::new();
    cbindgen::Builder::new()
        .with_src(Path::new(root).join("src/ffi/mod.rs"))
        .with_config(config)
        .generate()
        .expect("cbindgen generates the header")
        .write(&mut out);
    String::from_utf8(out).expect("header is UTF-8")
}

#[test]
fn committed_header_matches_cbindgen_output() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("include/urvm.h");
    let fresh = generate();
    if std::env::var_os("UPDATE_HEADER").is_some() {
        std::fs::write(&path, &fresh).expect("write include/urvm.h");
        return;
    }
    let committed = std::fs::read_to_string(&path).unwrap_or_default();
    if committed != fresh {
        let line = committed
            .lines()
            .zip(fresh.lines())
            .position(|(a, b)| a != b)
            .map_or_else(
                || committed.lines().count().min(fresh.lines().count()) + 1,
                |i| i + 1,
            );
        panic!(
            "include/urvm.h is out of date with src/ffi/ (first difference at line {line}); \
             regenerate it with `UPDATE_HEADER=1 cargo test --release --test header` and commit it"
        );
    }
}

#[test]
fn header_declares_the_version_and_cpp_guards() {
    let h = generate();
    for needle in [
        "#ifndef URVM_H",
        "extern \"C\" {",
        "#define URVM_VERSION_STRING",
        &format!(
            "#define URVM_VERSION_MAJOR {}",
            env!("CARGO_PKG_VERSION_MAJOR")
        ),
        "const char *urvm_version(void);",
        "const char *urvm_last_error_message(void);",
    ] {
        assert!(h.contains(needle), "header lacks `{needle}`");
    }
}

#[test]
fn cmake_package_version_matches_the_crate() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let v = std::fs::read_to_string(root.join("cmake/urvmConfigVersion.cmake"))
        .expect("cmake/urvmConfigVersion.cmake");
    let want = format!("set(PACKAGE_VERSION \"{}\")", env!("CARGO_PKG_VERSION"));
    assert!(
        v.contains(&want),
        "cmake/urvmConfigVersion.cmake lacks `{want}`"
    );
}

#[test]
fn status_all_lists_every_status_of_the_enum_in_value_order() {
    // `UrvmStatus_ALL` (written by cbindgen.toml) must name exactly the
    // enumerators of `enum UrvmStatus`, in value order, spelled as declared.
    let h = generate();
    let start = h.find("enum UrvmStatus\n").expect("enum UrvmStatus");
    let body = &h[start..h[start..].find("};").unwrap() + start];
    let mut declared: Vec<(i64, String)> = body
        .lines()
        .filter_map(|l| {
            let l = l.trim().trim_end_matches(',');
            let (name, value) = l.split_once(" = ")?;
            name.starts_with("URVM_STATUS_")
                .then(|| (value.parse().unwrap(), name.to_string()))
        })
        .collect();
    declared.sort();
    let names: Vec<String> = declared.into_iter().map(|(_, n)| n).collect();
    assert!(names.len() >= 11, "{names:?}");
    let line = h
        .lines()
        .find(|l| l.starts_with("#define UrvmStatus_ALL "))
        .expect("UrvmStatus_ALL");
    let list = line["#define UrvmStatus_ALL ".len()..]
        .trim()
        .trim_start_matches('{')
        .trim_end_matches('}');
    let listed: Vec<String> = list.split(',').map(|s| s.trim().to_string()).collect();
    assert_eq!(listed, names);
}
