//! Command handlers, one module per command family; the packing readers
//! and the error kinds they share live in [`crate::packing`] and
//! [`crate::error`] (re-exported here).

pub mod bench;
pub mod lab;
pub mod rve;

pub use crate::error::{BadInput, bad, exit_code};
pub use crate::packing::{
    PackingFormat, import_xyr, import_xyr_with, load_packing, packing_format, read_material,
    read_pack,
};

/// Print a cell summary (what `rve info` shows).
pub fn print_summary(s: &dem::homogenize::Summary) {
    println!("particles:    {}", s.particles);
    println!("contacts:     {}", s.contacts);
    println!("bonds:        {}", s.bonds);
    println!("porosity:     {:.4}", s.porosity);
    println!("coordination: {:.3}", s.coordination);
    println!("rattlers:     {}", s.rattlers);
    println!(
        "stress (Pa, compression +): xx {:.4e}  yy {:.4e}  xy {:.4e}",
        s.stress[0][0], s.stress[1][1], s.stress[0][1]
    );
    println!("unbalanced:   {:.3e}", s.unbalanced);
    println!("thickness:    {} m", s.thickness);
    println!("cell:         {:?}", s.cell);
    println!(
        "broken bonds: tension {} shear {}",
        s.broken[0], s.broken[1]
    );
    println!("dt:           {:.3e} s", s.dt);
}
