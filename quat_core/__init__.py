"""quat_core: the mathematics of Gortler's chapter 7, in numpy and plain Python."""
