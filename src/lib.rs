pub mod camera_grid;
pub mod reference;
