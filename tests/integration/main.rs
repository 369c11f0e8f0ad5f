mod cd;
mod x {}
