//! VTK XML files (format version 1.0) of a coupled run, for ParaView, VTK, PyVista and meshio:
//!
//! * `fields_SSSSSSSS.vti`: ImageData of the fluid fields as CELL data over the whole periodic
//!   box, an `n`^3 grid giving `n`^3 cells (origin 0, spacing dx, extent 0..n per axis);
//! * `particles_SSSSSSSS.vtu`: the particles as an UnstructuredGrid of VTK_VERTEX cells with
//!   point data (an UnstructuredGrid rather than PolyData because meshio reads only that);
//! * `run.pvd`: one collection of every frame with its time, for ParaView's time axis.
//!
//! `SSSSSSSS` is the fluid step of the run. Data are little-endian binary in one raw appended
//! block with `header_type="UInt64"` (each array preceded by its byte count); every file also
//! carries its time as the field-data array `TimeValue`, which ParaView and VTK's readers use.

use crate::util::atomic::write_atomic;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

/// The values of one data array.
#[derive(Debug, Clone, Copy)]
pub enum Values<'a> {
    /// VTK `Float64`.
    F64(&'a [f64]),
    /// VTK `Int64`.
    I64(&'a [i64]),
    /// VTK `Int32`.
    I32(&'a [i32]),
    /// VTK `UInt8`.
    U8(&'a [u8]),
}

impl Values<'_> {
    fn vtk_type(&self) -> &'static str {
        match self {
            Values::F64(_) => "Float64",
            Values::I64(_) => "Int64",
            Values::I32(_) => "Int32",
            Values::U8(_) => "UInt8",
        }
    }

    fn len(&self) -> usize {
        match self {
            Values::F64(v) => v.len(),
            Values::I64(v) => v.len(),
            Values::I32(v) => v.len(),
            Values::U8(v) => v.len(),
        }
    }

    fn append_le(&self, out: &mut Vec<u8>) {
        match self {
            Values::F64(v) => v
                .iter()
                .for_each(|x| out.extend_from_slice(&x.to_le_bytes())),
            Values::I64(v) => v
                .iter()
                .for_each(|x| out.extend_from_slice(&x.to_le_bytes())),
            Values::I32(v) => v
                .iter()
                .for_each(|x| out.extend_from_slice(&x.to_le_bytes())),
            Values::U8(v) => out.extend_from_slice(v),
        }
    }

    fn byte_len(&self) -> usize {
        self.len()
            * match self {
                Values::F64(_) | Values::I64(_) => 8,
                Values::I32(_) => 4,
                Values::U8(_) => 1,
            }
    }
}

/// A named data array of `components` values per tuple.
#[derive(Debug, Clone, Copy)]
pub struct Array<'a> {
    /// Array name as readers show it.
    pub name: &'a str,
    /// Values per tuple (1 scalar, 3 vector).
    pub components: usize,
    /// The values, tuple after tuple.
    pub values: Values<'a>,
}

impl<'a> Array<'a> {
    /// A scalar array of f64.
    pub fn scalar(name: &'a str, v: &'a [f64]) -> Self {
        Array {
            name,
            components: 1,
            values: Values::F64(v),
        }
    }
    /// A 3-vector array of f64 (`v.len()` = 3 x tuples).
    pub fn vector(name: &'a str, v: &'a [f64]) -> Self {
        Array {
            name,
            components: 3,
            values: Values::F64(v),
        }
    }
}

/// Builds the XML text and the raw appended block of one file.
struct Writer {
    xml: String,
    appended: Vec<u8>,
}

impl Writer {
    fn new(kind: &str) -> Self {
        let mut xml = String::new();
        xml.push_str("<?xml version=\"1.0\"?>\n");
        let _ = writeln!(
            xml,
            "<VTKFile type=\"{kind}\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">"
        );
        Writer {
            xml,
            appended: Vec::new(),
        }
    }

    /// A `<DataArray>` pointing into the appended block.
    fn array(&mut self, indent: &str, a: &Array) {
        let offset = self.appended.len();
        let _ = writeln!(
            self.xml,
            "{indent}<DataArray type=\"{}\" Name=\"{}\" NumberOfComponents=\"{}\" format=\"appended\" offset=\"{offset}\"/>",
            a.values.vtk_type(),
            a.name,
            a.components
        );
        self.appended
            .extend_from_slice(&(a.values.byte_len() as u64).to_le_bytes());
        a.values.append_le(&mut self.appended);
    }

    /// The time of the data set as field data `TimeValue` (s).
    fn time(&mut self, indent: &str, time: f64) {
        let _ = writeln!(
            self.xml,
            "{indent}<FieldData>\n{indent}  <DataArray type=\"Float64\" Name=\"TimeValue\" NumberOfTuples=\"1\" format=\"ascii\">{time:e}</DataArray>\n{indent}</FieldData>"
        );
    }

    fn finish(mut self) -> Vec<u8> {
        self.xml.push_str("  <AppendedData encoding=\"raw\">\n_");
        let mut out = self.xml.into_bytes();
        out.append(&mut self.appended);
        out.extend_from_slice(b"\n  </AppendedData>\n</VTKFile>\n");
        out
    }
}

fn check_len(a: &Array, tuples: usize, what: &str) -> std::io::Result<()> {
    if a.values.len() != a.components * tuples {
        return Err(std::io::Error::other(format!(
            "VTK array {}: {} values, expected {} ({} {what} x {} components)",
            a.name,
            a.values.len(),
            a.components * tuples,
            tuples,
            a.components
        )));
    }
    Ok(())
}

/// The bytes of an ImageData file of the periodic box of `n`^3 cells of side `dx` (m), origin 0,
/// with `cells` as cell data (each `n`^3 tuples, x fastest) at time `time` (s).
pub fn image_data(n: usize, dx: f64, time: f64, cells: &[Array]) -> std::io::Result<Vec<u8>> {
    let count = n * n * n;
    for a in cells {
        check_len(a, count, "cells")?;
    }
    let mut w = Writer::new("ImageData");
    let _ = writeln!(
        w.xml,
        "  <ImageData WholeExtent=\"0 {n} 0 {n} 0 {n}\" Origin=\"0 0 0\" Spacing=\"{dx:e} {dx:e} {dx:e}\">"
    );
    w.time("    ", time);
    let _ = writeln!(w.xml, "    <Piece Extent=\"0 {n} 0 {n} 0 {n}\">");
    w.xml.push_str("      <PointData>\n      </PointData>\n");
    w.xml.push_str("      <CellData>\n");
    for a in cells {
        w.array("        ", a);
    }
    w.xml
        .push_str("      </CellData>\n    </Piece>\n  </ImageData>\n");
    Ok(w.finish())
}

/// The bytes of an UnstructuredGrid file of points `pos` (m), one VTK_VERTEX cell each, with
/// `point_data` (each `pos.len()` tuples) at time `time` (s).
pub fn vertices(pos: &[[f64; 3]], time: f64, point_data: &[Array]) -> std::io::Result<Vec<u8>> {
    let np = pos.len();
    for a in point_data {
        check_len(a, np, "points")?;
    }
    let points: Vec<f64> = pos.iter().flatten().copied().collect();
    let connectivity: Vec<i64> = (0..np as i64).collect();
    let offsets: Vec<i64> = (1..=np as i64).collect();
    // VTK_VERTEX = 1
    let types = vec![1u8; np];
    let mut w = Writer::new("UnstructuredGrid");
    w.xml.push_str("  <UnstructuredGrid>\n");
    w.time("    ", time);
    let _ = writeln!(
        w.xml,
        "    <Piece NumberOfPoints=\"{np}\" NumberOfCells=\"{np}\">"
    );
    w.xml.push_str("      <PointData>\n");
    for a in point_data {
        w.array("        ", a);
    }
    w.xml.push_str("      </PointData>\n      <Points>\n");
    w.array("        ", &Array::vector("Points", &points));
    w.xml.push_str("      </Points>\n      <Cells>\n");
    for (name, v) in [
        ("connectivity", Values::I64(&connectivity)),
        ("offsets", Values::I64(&offsets)),
        ("types", Values::U8(&types)),
    ] {
        w.array(
            "        ",
            &Array {
                name,
                components: 1,
                values: v,
            },
        );
    }
    w.xml
        .push_str("      </Cells>\n    </Piece>\n  </UnstructuredGrid>\n");
    Ok(w.finish())
}

/// A `.pvd` collection: for each (fluid step, part) the time (s) and the file, relative to the
/// collection's folder. Kept in step order, so a restart that writes a frame again replaces it.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Collection {
    frames: BTreeMap<(u64, u32), (f64, String)>,
}

impl Collection {
    /// The collection in `path`, or an empty one where there is none; only the `<DataSet>`
    /// lines [`Collection::to_xml`] writes are understood (the step is read from the file name).
    pub fn load(path: &Path) -> Self {
        let mut c = Collection::default();
        let Ok(text) = std::fs::read_to_string(path) else {
            return c;
        };
        let attr = |line: &str, key: &str| -> Option<String> {
            let start = line.find(&format!(" {key}=\""))? + key.len() + 3;
            let end = start + line[start..].find('"')?;
            Some(line[start..end].to_string())
        };
        for line in text.lines().filter(|l| l.contains("<DataSet")) {
            let (Some(t), Some(part), Some(file)) = (
                attr(line, "timestep").and_then(|t| t.parse::<f64>().ok()),
                attr(line, "part").and_then(|p| p.parse::<u32>().ok()),
                attr(line, "file"),
            ) else {
                continue;
            };
            let step = file
                .rsplit('_')
                .next()
                .and_then(|s| s.split('.').next())
                .and_then(|s| s.parse::<u64>().ok());
            if let Some(step) = step {
                c.frames.insert((step, part), (t, file));
            }
        }
        c
    }

    /// Adds (or replaces) the frame of fluid step `step`, part `part`, at `time` (s).
    pub fn insert(&mut self, step: u64, part: u32, time: f64, file: String) {
        self.frames.insert((step, part), (time, file));
    }

    /// Number of datasets listed.
    pub fn len(&self) -> usize {
        self.frames.len()
    }

    /// Whether no dataset is listed.
    pub fn is_empty(&self) -> bool {
        self.frames.is_empty()
    }

    /// The collection's XML text.
    pub fn to_xml(&self) -> String {
        let mut s = String::from(
            "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"1.0\" byte_order=\"LittleEndian\">\n  <Collection>\n",
        );
        for ((_, part), (t, file)) in &self.frames {
            let _ = writeln!(
                s,
                "    <DataSet timestep=\"{t:e}\" group=\"\" part=\"{part}\" file=\"{file}\"/>"
            );
        }
        s.push_str("  </Collection>\n</VTKFile>\n");
        s
    }

    /// Writes the collection to `path` atomically.
    pub fn write(&self, path: &Path) -> std::io::Result<()> {
        write_atomic(path, self.to_xml().as_bytes())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn image_data_declares_the_whole_box_and_its_cells() {
        let n = 3;
        let a: Vec<f64> = (0..27).map(|x| x as f64).collect();
        let b = image_data(n, 0.5, 1.25, &[Array::scalar("p", &a)]).unwrap();
        let head = String::from_utf8_lossy(&b[..b.len().min(900)]).to_string();
        assert!(head.contains("WholeExtent=\"0 3 0 3 0 3\""), "{head}");
        assert!(head.contains("Origin=\"0 0 0\""), "{head}");
        assert!(head.contains("Spacing=\"5e-1 5e-1 5e-1\""), "{head}");
        assert!(
            head.contains("<CellData>") && head.contains("Name=\"p\""),
            "{head}"
        );
        assert!(head.contains(">1.25e0<"), "{head}");
        // appended block: '_' then u64 byte count then the values
        let mark = b"<AppendedData encoding=\"raw\">\n_";
        let us = b.windows(mark.len()).position(|w| w == mark).unwrap() + mark.len() - 1;
        let count = u64::from_le_bytes(b[us + 1..us + 9].try_into().unwrap());
        assert_eq!(count, 27 * 8);
        let x5 = f64::from_le_bytes(b[us + 9 + 40..us + 9 + 48].try_into().unwrap());
        assert_eq!(x5, 5.0);
        assert!(b.ends_with(b"\n  </AppendedData>\n</VTKFile>\n"));
    }

    #[test]
    fn arrays_of_the_wrong_length_are_refused() {
        let a = vec![0.0; 26];
        let e = image_data(3, 1.0, 0.0, &[Array::scalar("p", &a)]).unwrap_err();
        assert!(e.to_string().contains("p: 26 values, expected 27"), "{e}");
        let e = vertices(&[[0.0; 3]; 2], 0.0, &[Array::vector("v", &a[..3])]).unwrap_err();
        assert!(e.to_string().contains("v: 3 values, expected 6"), "{e}");
    }

    #[test]
    fn collection_round_trips_and_replaces_frames() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("run.pvd");
        let mut c = Collection::default();
        c.insert(10, 0, 0.5, "fields_00000010.vti".into());
        c.insert(10, 1, 0.5, "particles_00000010.vtu".into());
        c.insert(2, 0, 0.0, "fields_00000002.vti".into());
        c.write(&p).unwrap();
        let back = Collection::load(&p);
        assert_eq!(back, c);
        let text = c.to_xml();
        let first = text.find("fields_00000002").unwrap();
        assert!(first < text.find("fields_00000010").unwrap(), "{text}");
        let mut back = back;
        back.insert(10, 0, 0.75, "fields_00000010.vti".into());
        assert_eq!(back.len(), 3);
        assert!(back.to_xml().contains("timestep=\"7.5e-1\""));
        assert!(Collection::load(&dir.path().join("none.pvd")).is_empty());
    }
}
