mod x {}
mod md;
