//! FMUs built at test time, into a directory the test owns: the good ones (`faulty`,
//! compiled from `tests/fmu/faulty.c`, and the pythonfmu `Tank` of
//! `examples/fmu/tank.py`) and broken archives derived from any good FMU, one defect
//! each, for the loader's error paths. Every function returns the path of the `.fmu`
//! it wrote and panics (with the compiler's or pip's output) when it cannot build it.
//!
//! The broken archives share one signature, `fn(good: &Path, dir: &Path) -> PathBuf`,
//! and are listed in `BROKEN` for table-driven tests. Each keeps everything of `good`
//! that its defect does not replace, so the defect is the only thing wrong with it.

use std::fs::File;
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::process::Command;

use zip::write::SimpleFileOptions;
use zip::{CompressionMethod, ZipArchive, ZipWriter};

use crate::python::venv_python;
use crate::workspace;

/// `tests/fmu/`, the C sources, the FMI 2.0 headers (`include/`) and the model
/// description template of the FMUs built here.
pub fn fmu_src_dir() -> PathBuf {
    workspace().join("tests/fmu")
}

/// Run gcc with `args`, the FMI 2.0 headers of `tests/fmu/include` on the include path;
/// panics with gcc's output when it fails.
fn gcc(args: &[&str]) {
    let include = fmu_src_dir().join("include");
    let out = Command::new("gcc")
        .arg("-I")
        .arg(&include)
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("gcc cannot run (the FMU fixtures need it): {e}"));
    assert!(
        out.status.success(),
        "gcc {args:?} failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Compile `tests/fmu/faulty.c` into the shared library `so`, with the extra compiler
/// arguments `defines` (`-DFAULTY_MODE_START=6`, `-DFAULTY_NO_DOSTEP`).
fn compile_faulty(so: &Path, defines: &[&str]) {
    let src = fmu_src_dir().join("faulty.c");
    let mut args = vec!["-shared", "-fPIC", "-O1", "-Wall", "-Werror"];
    args.extend_from_slice(defines);
    args.extend([src.to_str().expect("UTF-8 path"), "-o"]);
    args.push(so.to_str().expect("UTF-8 path"));
    args.push("-lm");
    gcc(&args);
}

/// Compile `tests/fmu/host.c`, the minimal C master (see its header), into `dir/host`;
/// returns its path.
pub fn host_binary(dir: &Path) -> PathBuf {
    std::fs::create_dir_all(dir).expect("fixture directory");
    let exe = dir.join("host");
    let src = fmu_src_dir().join("host.c");
    gcc(&[
        "-O1",
        "-Wall",
        "-Werror",
        src.to_str().expect("UTF-8 path"),
        "-o",
        exe.to_str().expect("UTF-8 path"),
        "-ldl",
    ]);
    exe
}

/// Options of an ordinary (deflated) entry.
fn deflated() -> SimpleFileOptions {
    SimpleFileOptions::default().compression_method(CompressionMethod::Deflated)
}

/// Write a zip at `path` with the `(name, bytes)` entries, deflated.
fn write_zip(path: &Path, entries: &[(String, Vec<u8>)]) {
    let mut z = ZipWriter::new(File::create(path).expect("create the FMU"));
    for (name, bytes) in entries {
        z.start_file(name.as_str(), deflated()).expect("zip entry");
        z.write_all(bytes).expect("zip entry data");
    }
    z.finish().expect("finish the FMU");
}

/// `tests/fmu/faulty.c` as an FMU with `mode` starting at 0: `dir/faulty.fmu`. The modes
/// are documented in faulty.c; set them (and `fault_time`, `slow_factor`) as start
/// values before initialization. Mode 6 (fmi2Instantiate fails) needs
/// `faulty_fmu_with_mode`.
pub fn faulty_fmu(dir: &Path) -> PathBuf {
    faulty_fmu_with_mode(dir, 0)
}

/// `tests/fmu/faulty.c` as an FMU whose `mode` starts at `mode` (compiled in with
/// `-DFAULTY_MODE_START`, and the start value of its model description): `dir/faulty.fmu`
/// for 0, else `dir/faulty_mode<mode>.fmu`. The only way to get mode 6, whose
/// fmi2Instantiate returns NULL before any parameter can be set.
pub fn faulty_fmu_with_mode(dir: &Path, mode: i32) -> PathBuf {
    let name = if mode == 0 {
        "faulty".to_string()
    } else {
        format!("faulty_mode{mode}")
    };
    let build = dir.join(format!("{name}.build"));
    std::fs::create_dir_all(&build).expect("fixture directory");
    let so = build.join("faulty.so");
    compile_faulty(&so, &[&format!("-DFAULTY_MODE_START={mode}")]);
    let xml = faulty_model_description(mode);
    let fmu = dir.join(format!("{name}.fmu"));
    write_zip(
        &fmu,
        &[
            ("modelDescription.xml".into(), xml.into_bytes()),
            (
                "binaries/linux64/faulty.so".into(),
                std::fs::read(&so).expect("the compiled faulty.so"),
            ),
        ],
    );
    let _ = std::fs::remove_dir_all(&build);
    fmu
}

/// `tests/fmu/faulty.modelDescription.xml` with `mode` as the start value of `mode`.
pub fn faulty_model_description(mode: i32) -> String {
    let path = fmu_src_dir().join("faulty.modelDescription.xml");
    let template = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    assert!(
        template.contains("@MODE_START@"),
        "{} is no template",
        path.display()
    );
    template.replace("@MODE_START@", &mode.to_string())
}

/// The pythonfmu FMU of `examples/fmu/tank.py`, built with the tests' venv
/// (`pythonfmu build -f examples/fmu/tank.py -d DIR`): `dir/Tank.fmu`. A non-Python
/// process loading it needs `crate::python::python_env()`.
pub fn tank_fmu(dir: &Path) -> PathBuf {
    std::fs::create_dir_all(dir).expect("fixture directory");
    let script = workspace().join("examples/fmu/tank.py");
    let out = Command::new(venv_python())
        .args(["-m", "pythonfmu", "build", "-f"])
        .arg(&script)
        .arg("-d")
        .arg(dir)
        // pythonfmu imports the script from examples/fmu/: no __pycache__ there.
        .env("PYTHONDONTWRITEBYTECODE", "1")
        .output()
        .unwrap_or_else(|e| panic!("pythonfmu build cannot run: {e}"));
    assert!(
        out.status.success(),
        "pythonfmu build -f {} failed:\n{}{}",
        script.display(),
        String::from_utf8_lossy(&out.stderr),
        String::from_utf8_lossy(&out.stdout)
    );
    let fmu = dir.join("Tank.fmu");
    assert!(fmu.is_file(), "pythonfmu build wrote no {}", fmu.display());
    fmu
}

/// Extract the (trusted) FMU `fmu` into `dir` (created); returns `dir`, the FMU's root,
/// absolute as FMI's resource URI wants it.
pub fn unpack(fmu: &Path, dir: &Path) -> PathBuf {
    std::fs::create_dir_all(dir).expect("unpack directory");
    let mut z = ZipArchive::new(File::open(fmu).expect("open the FMU")).expect("a zip");
    z.extract(dir).expect("extract the FMU");
    std::path::absolute(dir).expect("absolute path")
}

/// The text of `modelDescription.xml` in the FMU `fmu`.
pub fn model_description(fmu: &Path) -> String {
    let mut z = ZipArchive::new(File::open(fmu).expect("open the FMU")).expect("a zip");
    let mut text = String::new();
    z.by_name("modelDescription.xml")
        .expect("modelDescription.xml")
        .read_to_string(&mut text)
        .expect("UTF-8 model description");
    text
}

/// The value of attribute `attr` of the first `<element ...>` in `xml`, if any (enough
/// for the machine-written descriptions here: no `>` inside attribute values).
pub fn xml_attr(xml: &str, element: &str, attr: &str) -> Option<String> {
    let start = xml.find(&format!("<{element}"))?;
    let tag = &xml[start..start + xml[start..].find('>')?];
    attrs(tag)
        .into_iter()
        .find(|(k, _)| k == attr)
        .map(|(_, v)| v)
}

/// The `name="value"` pairs of a start tag's text (`<Name a="1" b="2"`), in order.
fn attrs(tag: &str) -> Vec<(String, String)> {
    let mut out = Vec::new();
    let mut rest = tag;
    while let Some(eq) = rest.find('=') {
        let name = rest[..eq]
            .rsplit(|c: char| c.is_whitespace())
            .next()
            .unwrap_or("")
            .to_string();
        let after = rest[eq + 1..].trim_start();
        let Some(quote) = after.chars().next().filter(|c| *c == '"' || *c == '\'') else {
            break;
        };
        let Some(end) = after[1..].find(quote) else {
            break;
        };
        out.push((name, after[1..1 + end].to_string()));
        rest = &after[end + 2..];
    }
    out
}

/// The co-simulation model identifier of the FMU `fmu` (the name of its binaries).
pub fn model_identifier(fmu: &Path) -> String {
    xml_attr(&model_description(fmu), "CoSimulation", "modelIdentifier")
        .unwrap_or_else(|| panic!("{} declares no <CoSimulation>", fmu.display()))
}

/// Copy the entries of the good FMU `good` for which `keep(name)` holds into `z`,
/// without recompressing them.
fn copy_entries(z: &mut ZipWriter<File>, good: &Path, keep: impl Fn(&str) -> bool) {
    let mut src = ZipArchive::new(File::open(good).expect("open the good FMU")).expect("a zip");
    for i in 0..src.len() {
        let entry = src.by_index_raw(i).expect("zip entry");
        if keep(entry.name()) {
            z.raw_copy_file(entry).expect("copy the zip entry");
        }
    }
}

/// `dir/<name>.fmu`, created (with `dir`) for writing.
fn broken_writer(dir: &Path, name: &str) -> (PathBuf, ZipWriter<File>) {
    std::fs::create_dir_all(dir).expect("fixture directory");
    let path = dir.join(format!("{name}.fmu"));
    let z = ZipWriter::new(File::create(&path).expect("create the FMU"));
    (path, z)
}

/// `good` with its `modelDescription.xml` replaced by `xml`, as `dir/<name>.fmu`.
fn with_model_description(good: &Path, dir: &Path, name: &str, xml: &str) -> PathBuf {
    let (path, mut z) = broken_writer(dir, name);
    z.start_file("modelDescription.xml", deflated())
        .expect("zip entry");
    z.write_all(xml.as_bytes()).expect("zip entry data");
    copy_entries(&mut z, good, |n| n != "modelDescription.xml");
    z.finish().expect("finish the FMU");
    path
}

/// `good` plus the entries `add` writes, as `dir/<name>.fmu`.
fn with_extra(
    good: &Path,
    dir: &Path,
    name: &str,
    add: impl FnOnce(&mut ZipWriter<File>) -> zip::result::ZipResult<()>,
) -> PathBuf {
    let (path, mut z) = broken_writer(dir, name);
    copy_entries(&mut z, good, |_| true);
    add(&mut z).expect("the extra entries");
    z.finish().expect("finish the FMU");
    path
}

/// Not a zip at all: the text of `good`'s model description, as `dir/not_a_zip.fmu`.
pub fn not_a_zip(good: &Path, dir: &Path) -> PathBuf {
    std::fs::create_dir_all(dir).expect("fixture directory");
    let path = dir.join("not_a_zip.fmu");
    std::fs::write(&path, model_description(good)).expect("write");
    path
}

/// `good` without its `modelDescription.xml`: `dir/without_model_description.fmu`.
pub fn without_model_description(good: &Path, dir: &Path) -> PathBuf {
    let (path, mut z) = broken_writer(dir, "without_model_description");
    copy_entries(&mut z, good, |n| n != "modelDescription.xml");
    z.finish().expect("finish the FMU");
    path
}

/// `good` whose `modelDescription.xml` is not well-formed XML (its closing root tag
/// replaced by an unterminated start tag): `dir/malformed_model_description.fmu`.
pub fn malformed_model_description(good: &Path, dir: &Path) -> PathBuf {
    let xml = model_description(good);
    let end = xml
        .rfind("</fmiModelDescription>")
        .expect("a closing root tag");
    let broken = format!("{}<ModelVariables broken=\n", &xml[..end]);
    with_model_description(good, dir, "malformed_model_description", &broken)
}

/// The attributes FMI 2.0 allows on `<ModelExchange>` (the others of `<CoSimulation>`
/// are co-simulation only).
const MODEL_EXCHANGE_ATTRS: &[&str] = &[
    "modelIdentifier",
    "needsExecutionTool",
    "completedIntegratorStepNotNeeded",
    "canBeInstantiatedOnlyOncePerProcess",
    "canNotUseMemoryManagementFunctions",
    "canGetAndSetFMUstate",
    "canSerializeFMUstate",
    "providesDirectionalDerivative",
];

/// `good` whose description declares `<ModelExchange>` only (its `<CoSimulation>`
/// element renamed, with the attributes model exchange allows, so the description stays
/// valid): `dir/model_exchange_only.fmu`.
pub fn model_exchange_only(good: &Path, dir: &Path) -> PathBuf {
    let xml = model_description(good);
    let start = xml.find("<CoSimulation").expect("a <CoSimulation> element");
    let tag_end = start + xml[start..].find('>').expect("a closed start tag");
    let self_closing = xml[..tag_end].ends_with('/');
    let end = if self_closing {
        tag_end + 1
    } else {
        let close = "</CoSimulation>";
        start + xml[start..].find(close).expect("</CoSimulation>") + close.len()
    };
    let kept: String = attrs(&xml[start..tag_end])
        .into_iter()
        .filter(|(k, _)| MODEL_EXCHANGE_ATTRS.contains(&k.as_str()))
        .map(|(k, v)| format!(" {k}=\"{v}\""))
        .collect();
    let me = format!("<ModelExchange{kept}/>");
    let patched = format!("{}{me}{}", &xml[..start], &xml[end..]);
    with_model_description(good, dir, "model_exchange_only", &patched)
}

/// `good` with no binary for this platform: its `binaries/` replaced by
/// `binaries/win64/<modelIdentifier>.dll` (a stub): `dir/no_binary_for_platform.fmu`.
pub fn no_binary_for_platform(good: &Path, dir: &Path) -> PathBuf {
    let id = model_identifier(good);
    let (path, mut z) = broken_writer(dir, "no_binary_for_platform");
    copy_entries(&mut z, good, |n| !n.starts_with("binaries/"));
    z.start_file(format!("binaries/win64/{id}.dll"), deflated())
        .expect("zip entry");
    z.write_all(b"MZ not really a Windows DLL\n")
        .expect("zip entry data");
    z.finish().expect("finish the FMU");
    path
}

/// `good` whose `binaries/linux64/<modelIdentifier>.so` lacks `fmi2DoStep` (faulty.c
/// compiled with `-DFAULTY_NO_DOSTEP`): `dir/missing_symbol.fmu`.
pub fn missing_symbol(good: &Path, dir: &Path) -> PathBuf {
    let id = model_identifier(good);
    let build = dir.join("missing_symbol.build");
    std::fs::create_dir_all(&build).expect("fixture directory");
    let so = build.join(format!("{id}.so"));
    compile_faulty(&so, &["-DFAULTY_NO_DOSTEP"]);
    let binary = format!("binaries/linux64/{id}.so");
    let (path, mut z) = broken_writer(dir, "missing_symbol");
    copy_entries(&mut z, good, |n| n != binary);
    z.start_file(binary.as_str(), deflated())
        .expect("zip entry");
    z.write_all(&std::fs::read(&so).expect("the compiled library"))
        .expect("zip entry data");
    z.finish().expect("finish the FMU");
    let _ = std::fs::remove_dir_all(&build);
    path
}

/// `good` plus an entry named `../evil.txt` (outside the extraction directory):
/// `dir/zip_slip.fmu`.
pub fn zip_slip(good: &Path, dir: &Path) -> PathBuf {
    with_extra(good, dir, "zip_slip", |z| {
        z.start_file("../evil.txt", deflated())?;
        z.write_all(b"written outside the FMU's directory\n")?;
        Ok(())
    })
}

/// `good` plus an entry with the absolute name `/tmp/evil.txt`:
/// `dir/absolute_path_entry.fmu`.
pub fn absolute_path_entry(good: &Path, dir: &Path) -> PathBuf {
    with_extra(good, dir, "absolute_path_entry", |z| {
        z.start_file("/tmp/evil.txt", deflated())?;
        z.write_all(b"written at an absolute path\n")?;
        Ok(())
    })
}

/// `good` plus `resources/evil`, an entry whose unix mode is a symlink (to `/etc`):
/// `dir/symlink_entry.fmu`.
pub fn symlink_entry(good: &Path, dir: &Path) -> PathBuf {
    with_extra(good, dir, "symlink_entry", |z| {
        z.add_symlink("resources/evil", "/etc", SimpleFileOptions::default())
    })
}

/// How many tiny entries `too_many_entries` adds.
pub const TOO_MANY_ENTRIES: usize = 20_000;

/// `good` plus `TOO_MANY_ENTRIES` one-byte entries `resources/many/NNNNN.txt`:
/// `dir/too_many_entries.fmu`.
pub fn too_many_entries(good: &Path, dir: &Path) -> PathBuf {
    with_extra(good, dir, "too_many_entries", |z| {
        let stored = SimpleFileOptions::default().compression_method(CompressionMethod::Stored);
        for i in 0..TOO_MANY_ENTRIES {
            z.start_file(format!("resources/many/{i:05}.txt"), stored)?;
            z.write_all(b"x")?;
        }
        Ok(())
    })
}

/// The inflated size of `zip_bomb`'s entry: 1 GiB + 1 MiB of zeros.
pub const ZIP_BOMB_BYTES: u64 = (1 << 30) + (1 << 20);

/// `good` plus `resources/bomb.bin`, `ZIP_BOMB_BYTES` of zeros deflated to about 1 MB
/// (deflate's ratio limit is about 1032:1), written streaming, 1 MiB at a time:
/// `dir/zip_bomb.fmu`.
pub fn zip_bomb(good: &Path, dir: &Path) -> PathBuf {
    with_extra(good, dir, "zip_bomb", |z| {
        z.start_file("resources/bomb.bin", deflated().compression_level(Some(1)))?;
        let chunk = vec![0u8; 1 << 20];
        for _ in 0..ZIP_BOMB_BYTES / chunk.len() as u64 {
            z.write_all(&chunk)?;
        }
        Ok(())
    })
}

/// A broken archive's builder: `(good FMU, directory) -> path`.
pub type Broken = fn(&Path, &Path) -> PathBuf;

/// Every broken archive, by name (its file's stem).
pub const BROKEN: &[(&str, Broken)] = &[
    ("not_a_zip", not_a_zip),
    ("without_model_description", without_model_description),
    ("malformed_model_description", malformed_model_description),
    ("model_exchange_only", model_exchange_only),
    ("no_binary_for_platform", no_binary_for_platform),
    ("missing_symbol", missing_symbol),
    ("zip_slip", zip_slip),
    ("absolute_path_entry", absolute_path_entry),
    ("symlink_entry", symlink_entry),
    ("too_many_entries", too_many_entries),
    ("zip_bomb", zip_bomb),
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn attributes_of_a_start_tag() {
        let xml = r#"<?xml version="1.0"?><fmiModelDescription guid="{x}">
            <CoSimulation modelIdentifier="Tank" canHandleVariableCommunicationStepSize='true'
              needsExecutionTool="true"/>"#;
        assert_eq!(
            xml_attr(xml, "CoSimulation", "modelIdentifier").as_deref(),
            Some("Tank")
        );
        assert_eq!(
            xml_attr(
                xml,
                "CoSimulation",
                "canHandleVariableCommunicationStepSize"
            )
            .as_deref(),
            Some("true")
        );
        assert_eq!(
            xml_attr(xml, "fmiModelDescription", "guid").as_deref(),
            Some("{x}")
        );
        assert_eq!(xml_attr(xml, "ModelExchange", "modelIdentifier"), None);
        assert_eq!(xml_attr(xml, "CoSimulation", "nope"), None);
    }

    #[test]
    fn the_template_has_the_guid_of_the_source() {
        let xml = faulty_model_description(6);
        assert!(xml.contains(r#"<Integer start="6""#), "{xml}");
        let src = std::fs::read_to_string(fmu_src_dir().join("faulty.c")).unwrap();
        let guid = xml_attr(&xml, "fmiModelDescription", "guid").unwrap();
        assert!(
            src.contains(&format!("#define FAULTY_GUID \"{guid}\"")),
            "faulty.c and its model description disagree on the GUID {guid}"
        );
    }
}
