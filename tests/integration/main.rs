mod app;
mod x {}
