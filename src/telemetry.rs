//! Telemetry as CSV: one row per robot per recorded tick, in SI units, long format (a `robot` column),
//! so that pandas, R or a spreadsheet can pivot it. Numbers are printed in Rust's shortest round-trip
//! form, so equal runs give byte-equal files.

use crate::sim::Row;
use std::io::{self, Write};

/// The header of telemetry.csv.
pub const HEADER: &str = "t_s,robot,x_m,y_m,theta_rad,vx_mps,vy_mps,omega_rad_s,x_ref_m,y_ref_m,theta_ref_rad,\
x_meas_m,y_meas_m,theta_meas_rad,e_x_m,e_y_m,e_theta_rad,u1_v,u2_v,u3_v,u1_req_v,u2_req_v,u3_req_v,over_limit,m_hat_kg,j_hat_kg_m2,k_hat_n,mass_kg,inertia_kg_m2,fw_hat_n,ft_hat_n";

/// `text` as one CSV field (RFC 4180): quoted, with quotes doubled, when it holds a comma, a quote
/// or a line break; as it is otherwise.
pub fn csv_field(text: &str) -> String {
    if text.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", text.replace('"', "\"\""))
    } else {
        text.to_string()
    }
}

/// Writes telemetry rows to any writer.
pub struct CsvWriter<W: Write> {
    out: W,
    /// The robots' names as CSV fields.
    names: Vec<String>,
}

impl<W: Write> CsvWriter<W> {
    /// Writes the header; `names` are the robots' names by index.
    pub fn new(mut out: W, names: Vec<String>) -> io::Result<Self> {
        writeln!(out, "{HEADER}")?;
        let names = names.iter().map(|n| csv_field(n)).collect();
        Ok(Self { out, names })
    }

    /// The robots' names from now on (another scene was loaded).
    pub fn set_names(&mut self, names: Vec<String>) {
        self.names = names.iter().map(|n| csv_field(n)).collect();
    }

    /// Writes row `r` as one CSV line, the robot by its name ("?" for an index without one).
    pub fn write(&mut self, r: &Row) -> io::Result<()> {
        let (p, v, z) = (r.state.pose, r.state.twist, r.reference.z);
        let (u, q) = (r.output.applied_v, r.output.requested_v);
        let name = self.names.get(r.robot).map(String::as_str).unwrap_or("?");
        write!(
            self.out,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            r.t_s,
            name,
            p.x,
            p.y,
            p.z,
            v.x,
            v.y,
            v.z,
            z.x,
            z.y,
            z.z,
            r.measured.pose.x,
            r.measured.pose.y,
            r.measured.pose.z,
            r.error.x,
            r.error.y,
            r.error.z,
            u[0],
            u[1],
            u[2],
            q[0],
            q[1],
            q[2],
            u8::from(r.output.over_limit)
        )?;
        match r.estimates {
            Some(e) => write!(self.out, ",{},{},{}", e.m_hat_kg, e.j_hat_kg_m2, e.k_hat_n)?,
            None => write!(self.out, ",,,")?,
        }
        write!(self.out, ",{},{}", r.mass_kg, r.inertia_kg_m2)?;
        match r.friction_hat_n {
            Some([fw, ft]) => writeln!(self.out, ",{fw},{ft}"),
            None => writeln!(self.out, ",,"),
        }
    }

    /// Flushes and returns the writer.
    pub fn finish(mut self) -> io::Result<W> {
        self.out.flush()?;
        Ok(self.out)
    }
}

#[cfg(test)]
mod tests {
    use super::csv_field;

    #[test]
    fn names_with_commas_quotes_or_newlines_are_quoted() {
        assert_eq!(csv_field("robot-1"), "robot-1");
        assert_eq!(csv_field("a,b"), "\"a,b\"");
        assert_eq!(csv_field("say \"hi\""), "\"say \"\"hi\"\"\"");
        assert_eq!(csv_field("two\nlines"), "\"two\nlines\"");
    }
}
