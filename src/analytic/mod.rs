//! Analytic modal solution of the free-free rod under a periodic end force (paper Eqs. 19-25).
