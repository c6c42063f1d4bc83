//! VTK XML PolyData (`.vtp`, ASCII) for particle frames: points with velocity and speed, and
//! one vertex cell per point, so ParaView shows them with any glyph filter.

use scmflow_interface::ipc::Element;
use std::fmt::Write;

/// One frame as a `.vtp` document.
pub fn polydata(els: &[Element]) -> String {
    let n = els.len();
    let mut s = String::with_capacity(n * 120 + 1024);
    s.push_str("<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" version=\"0.1\" byte_order=\"LittleEndian\">\n  <PolyData>\n");
    let _ = writeln!(
        s,
        "    <Piece NumberOfPoints=\"{n}\" NumberOfVerts=\"{n}\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">"
    );
    s.push_str("      <Points>\n        <DataArray type=\"Float32\" NumberOfComponents=\"3\" format=\"ascii\">\n");
    for e in els {
        let _ = writeln!(s, "          {} {} {}", e.pos[0], e.pos[1], e.pos[2]);
    }
    s.push_str("        </DataArray>\n      </Points>\n      <PointData Vectors=\"velocity\" Scalars=\"speed\">\n");
    s.push_str("        <DataArray type=\"Float32\" Name=\"velocity\" NumberOfComponents=\"3\" format=\"ascii\">\n");
    for e in els {
        let _ = writeln!(s, "          {} {} {}", e.vel[0], e.vel[1], e.vel[2]);
    }
    s.push_str("        </DataArray>\n        <DataArray type=\"Float32\" Name=\"speed\" format=\"ascii\">\n");
    for e in els {
        let _ = writeln!(s, "          {}", e.speed);
    }
    s.push_str("        </DataArray>\n      </PointData>\n      <Verts>\n        <DataArray type=\"Int32\" Name=\"connectivity\" format=\"ascii\">\n");
    for k in 0..n {
        let _ = writeln!(s, "          {k}");
    }
    s.push_str("        </DataArray>\n        <DataArray type=\"Int32\" Name=\"offsets\" format=\"ascii\">\n");
    for k in 1..=n {
        let _ = writeln!(s, "          {k}");
    }
    s.push_str("        </DataArray>\n      </Verts>\n    </Piece>\n  </PolyData>\n</VTKFile>\n");
    s
}
