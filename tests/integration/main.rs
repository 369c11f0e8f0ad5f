mod x {}
mod session;
