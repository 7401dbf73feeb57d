pub fn _x(){}
pub mod ept;
