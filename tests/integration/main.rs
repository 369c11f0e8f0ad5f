mod x {}
mod contact;
