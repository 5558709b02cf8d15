# The swept and kinematic pairwise disk tests shared by the compiled kernels (``search/_core.pyx``,
# ``search/_lacam.pyx``), operation for operation the scalar reference
# (``search.conflicts._scalar_motion_conflict``): inline, so each kernel compiles its own copy.


cdef inline double psd2(double px, double py, double ax, double ay, double bx, double by) noexcept nogil:
    """The squared distance from p to the segment a-b."""
    cdef double dx = bx - ax, dy = by - ay, qx = px - ax, qy = py - ay
    cdef double den = dx * dx + dy * dy
    cdef double s, r
    if den <= 0:
        s = 0.0
    else:
        r = (qx * dx + qy * dy) / den
        s = r if r > 0.0 else 0.0  # Python's max(0.0, r)
        s = s if s < 1.0 else 1.0  # min(1.0, s)
    cdef double ex = qx - s * dx, ey = qy - s * dy
    return ex * ex + ey * ey


cdef inline double cross3(double ox, double oy, double px, double py, double qx, double qy) noexcept nogil:
    return (px - ox) * (qy - oy) - (py - oy) * (qx - ox)


cdef inline bint disks_meet(bint kinematic, double a0x, double a0y, double a1x, double a1y, double b0x, double b0y,
                            double b1x, double b1y, double thr2) noexcept nogil:
    """Whether the moves a0 -> a1 and b0 -> b1 conflict, ``thr2`` the square of the radii's sum
    plus the tolerance: the ends overlap, or (kinematic) the relative motion comes within it, or
    (swept) the segments cross or come within it."""
    cdef double ex = a1x - b1x, ey = a1y - b1y
    if ex * ex + ey * ey < thr2:
        return True
    if kinematic:
        return psd2(0.0, 0.0, a0x - b0x, a0y - b0y, a1x - b1x, a1y - b1y) < thr2
    cdef double d1 = cross3(b0x, b0y, b1x, b1y, a0x, a0y), d2 = cross3(b0x, b0y, b1x, b1y, a1x, a1y)
    cdef double d3 = cross3(a0x, a0y, a1x, a1y, b0x, b0y), d4 = cross3(a0x, a0y, a1x, a1y, b1x, b1y)
    if ((d1 > 0 > d2) or (d1 < 0 < d2)) and ((d3 > 0 > d4) or (d3 < 0 < d4)):
        return True
    cdef double m = psd2(a0x, a0y, b0x, b0y, b1x, b1y)
    cdef double q = psd2(a1x, a1y, b0x, b0y, b1x, b1y)
    if q < m:  # Python's min keeps the first of equals
        m = q
    q = psd2(b0x, b0y, a0x, a0y, a1x, a1y)
    if q < m:
        m = q
    q = psd2(b1x, b1y, a0x, a0y, a1x, a1y)
    if q < m:
        m = q
    return m < thr2
