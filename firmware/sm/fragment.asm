; fragment.asm -- rasterisation's per-sample test and the per-fragment operations: one thread per
; sample, four threads (a 2x2 quad) per binned quad, eight quads to a 32-lane warp.
;
; The controller (firmware.sm.pipeline3d) sets each triangle up and bins it into the 2x2 quads
; its edges may touch; a launch holds no quad twice (so no two lanes of a launch ever touch the
; same pixel: the quads a triangle shares with an earlier one go to a later launch, and the
; order of the triangles at every pixel is their submission order).  Lane l of quad q is pixel
; (x + (l & 1), y + (l >> 1)).  Per sample:
;
; 1. scissor: outside the rectangle (the buffer's own when the scissor test is off) -> discarded;
; 2. the three edge functions w_i = A_i px + B_i py + C_i (exact 32-bit integers, w_i = 16 (a_i px + b_i py) + C_i; C_i carries the
;    pixel centre and the top-left rule as a bias of -1 on edges that are neither top nor left,
;    so a sample is covered when every w_i >= 0) -> not covered: no fragment;
; 3. depth from the triangle's plane in 1/64 depth units, z = (zC + zA px + zB py) >> 6, clamped
;    to 0 .. 2^24 - 1 (exact: the controller's numpy gives the same integer);
; 4. early depth test (when neither the alpha test nor the stencil test is on, so the result
;    cannot differ): the fragment is discarded before it is shaded;
; 5. colour (and alpha) interpolated perspective-correctly from the edge weights:
;    c = sum (w_i / W_i) c_i / sum w_i / W_i  (the controller stores 1 / W_i and c_i in 8 bits);
;    Phong: P and N interpolated the same way, N normalised, and the lighting of vertex.asm at the
;    fragment (c_i is then the object colour Od), clamped to 1;
; 6. otherwise (late tests), in OpenGL's order: alpha test, stencil test (with its fail,
;    depth-fail and depth-pass operations, the write mask), depth test, depth write;
; 7. blend: c = a c_src + (1 - a) c_dst for red, green, blue (glBlendFunc(GL_SRC_ALPHA,
;    GL_ONE_MINUS_SRC_ALPHA)); the alpha stored is the fragment's own;
; 8. the frame buffer: an 8-bit 3-3-2 colour index (STB) or 32-bit RGBA, red in the low byte (STG).
;
; Comparison functions are OpenGL's encodings' low three bits (gl.h: GL_NEVER 0x0200 ...
; GL_ALWAYS 0x0207): bit 0 passes "less", bit 1 "equal", bit 2 "greater", the fragment's value
; compared with the stored one (alpha: with the reference; stencil: ref & mask with s & mask).
; Stencil operations: 0 keep, 1 zero, 2 replace, 3 incr (saturating), 4 decr (saturating), 5 invert.
;
; Triangle record (16 words, 15 used; for Phong 64 words, 34 used): +0 (a_i | b_i << 16, C_i) for edges 0, 1, 2 (a_i, b_i 16-bit signed:
;   w_i = 16 (a_i px + b_i py) + C_i), +24 zA zB zC, +36 1/W0 1/W1 1/W2, +48 the corners' colours,
;   8 bits each: r | g << 8 | b << 16 | a << 24 (one load per corner: a load costs the simulated
;   SM far more than the shifts that unpack it); for Phong +64 the corners' eye positions P0 P1 P2
;   and +100 their unit eye normals N0 N1 N2 (floats, 3 each).
; Quad (1 word): triangle << 20 | y << 10 | x, the quad's coordinates (its top-left pixel / 2).
; Parameters: c[0] lanes (4 x quads, whole blocks), c[1] quads' byte address, c[2] triangles' byte address,
;   c[3] colour buffer's byte address (pixel 0, 0), c[4] its bytes per row, c[5] format (0: 3-3-2,
;   1: RGBA), c[6] depth buffer's byte address, c[7] its bytes per row, c[8] scissor x0, c[9] x1,
;   c[10] y0, c[11] y1, c[12] flags (1 early depth, 2 alpha test, 4 stencil test, 8 blend,
;   16 depth write), c[13] depth function, c[14] alpha function, c[15] alpha reference (float),
;   c[16] stencil function, c[17] reference, c[18] compare mask, c[19] write mask, c[20] fail op,
;   c[21] depth-fail op, c[22] depth-pass op, c[23] stencil buffer's byte address (words),
;   c[24] its bytes per row, c[25] 1: the fast path (early depth test, no blending, 3-3-2, not Phong),
;   c[26] 1: Phong shading, c[27] the light table's byte address (vertex.asm's layout), c[28] lights,
;   c[29] n's integer part, c[30] its 8 fractional bits, c[31..33] ka Ia (rgb), c[34] 1: parallel,
;   c[35] log2 of a triangle record's bytes (6; Phong: 8).
; The scissor is given by its first and last column and row (c[9], c[11]: the last, inclusive).
;
; Cost: the simulator spends most on memory instructions and on guarded branches and exits (each
; first runs the warps' deferred arithmetic), so the record is loaded in one burst, scissor and
; coverage share one exit, the early test needs no branch, and the controller pads the quads to
; whole blocks with quads of a null triangle (every w = -1) instead of a bound check.

        S2R   R0, SR_GTID
        MOVI  R31, 0
        SHR   R3, R0, 2             ; my quad
        SHL   R3, R3, 2
        LDC   R4, c[1]
        IADD  R3, R3, R4
        LDG   R6, [R3+0]            ; triangle << 20 | quad y << 10 | quad x
        AND   R1, R0, 1
        SHR   R2, R0, 1
        AND   R2, R2, 1
        AND   R7, R6, 1023
        SHL   R7, R7, 1
        IADD  R1, R1, R7            ; px
        SHR   R7, R6, 10
        AND   R7, R7, 1023
        SHL   R7, R7, 1
        IADD  R2, R2, R7            ; py
        SHR   R5, R6, 20
        LDC   R3, c[35]             ; log2 of a record's bytes
        SHL   R5, R5, R3
        LDC   R3, c[2]
        IADD  R5, R5, R3            ; my triangle's record
        LDC   R3, c[7]
        LDC   R4, c[6]
        IMAD  R14, R2, R3, R4
        SHL   R3, R1, 2
        IADD  R14, R14, R3          ; my depth word
        LDG   R6, [R5+0]            ; a0 | b0 << 16
        LDG   R7, [R5+4]            ; C0
        LDG   R8, [R5+8]
        LDG   R9, [R5+12]
        LDG   R10, [R5+16]
        LDG   R11, [R5+20]
        LDG   R12, [R5+24]          ; zA
        LDG   R13, [R5+28]          ; zB
        LDG   R15, [R5+32]          ; zC
        LDG   R17, [R5+36]          ; 1 / W0
        LDG   R18, [R5+40]
        LDG   R19, [R5+44]
        LDG   R20, [R5+48]          ; corner 0: r | g << 8 | b << 16 | a << 24
        LDG   R21, [R5+52]
        LDG   R22, [R5+56]
        LDG   R16, [R14+0]          ; d, the Z-buffer's
; ---- 1. and 2. scissor and coverage: every edge function and every scissor side >= 0
        SHL   R3, R6, 16
        SRA   R3, R3, 16
        SRA   R6, R6, 16
        IMUL  R3, R3, R1
        IMAD  R3, R6, R2, R3
        SHL   R3, R3, 4
        IADD  R7, R7, R3            ; w0 = 16 (a0 px + b0 py) + C0
        SHL   R3, R8, 16
        SRA   R3, R3, 16
        SRA   R8, R8, 16
        IMUL  R3, R3, R1
        IMAD  R3, R8, R2, R3
        SHL   R3, R3, 4
        IADD  R9, R9, R3            ; w1
        SHL   R3, R10, 16
        SRA   R3, R3, 16
        SRA   R10, R10, 16
        IMUL  R3, R3, R1
        IMAD  R3, R10, R2, R3
        SHL   R3, R3, 4
        IADD  R11, R11, R3          ; w2
        OR    R23, R7, R9
        OR    R23, R23, R11
        LDC   R3, c[8]
        ISUB  R4, R1, R3            ; px - x0
        OR    R23, R23, R4
        LDC   R3, c[9]
        ISUB  R4, R3, R1            ; x1 - px
        OR    R23, R23, R4
        LDC   R3, c[10]
        ISUB  R4, R2, R3
        OR    R23, R23, R4
        LDC   R3, c[11]
        ISUB  R4, R3, R2
        OR    R23, R23, R4
        ISETP.LT P0, R23, R31
    @P0 EXIT                        ; outside the scissor or an edge: no fragment
; ---- 3. depth; 4. the early depth test
        IMAD  R15, R13, R2, R15
        IMAD  R15, R12, R1, R15
        SRA   R15, R15, 6
        IMAX  R15, R15, R31
        LI    R3, 16777215
        IMIN  R15, R15, R3          ; z
        LDC   R24, c[12]            ; flags
        LDC   R25, c[13]            ; depth function
        ISETP.LT P2, R15, R16
        ISETP.EQ P3, R15, R16
        MOVI  R26, 4
    @P2 MOVI  R26, 1
    @P3 MOVI  R26, 2
        AND   R26, R26, R25         ; not 0: the depth test passes
        AND   R3, R24, 1
        XOR   R4, R3, 1
        OR    R4, R4, R26
        ISETP.EQ P0, R4, R31
    @P0 EXIT                        ; the early test failed: never shaded
        AND   R3, R24, 17
        MOVI  R4, 17
        ISETP.EQ P0, R3, R4
    @P0 STG   [R14+0], R15          ; early depth write
; ---- 5. perspective-correct colour and alpha from the corners' 8-bit RGBA
        I2F   R7, R7
        I2F   R9, R9
        I2F   R11, R11
        FMUL  R7, R7, R17
        FMUL  R9, R9, R18
        FMUL  R11, R11, R19         ; w_i / W_i
        FADD  R3, R7, R9
        FADD  R3, R3, R11
        RCP   R3, R3
        LI    R4, 0.003921569       ; 1 / 255
        FMUL  R3, R3, R4
        FMUL  R7, R7, R3
        FMUL  R9, R9, R3
        FMUL  R11, R11, R3          ; the weights, over 255
        AND   R3, R20, 255
        I2F   R3, R3
        FMUL  R27, R3, R7
        AND   R3, R21, 255
        I2F   R3, R3
        FFMA  R27, R3, R9, R27
        AND   R3, R22, 255
        I2F   R3, R3
        FFMA  R27, R3, R11, R27     ; red
        SHR   R3, R20, 8
        AND   R3, R3, 255
        I2F   R3, R3
        FMUL  R28, R3, R7
        SHR   R3, R21, 8
        AND   R3, R3, 255
        I2F   R3, R3
        FFMA  R28, R3, R9, R28
        SHR   R3, R22, 8
        AND   R3, R3, 255
        I2F   R3, R3
        FFMA  R28, R3, R11, R28     ; green
        SHR   R3, R20, 16
        AND   R3, R3, 255
        I2F   R3, R3
        FMUL  R29, R3, R7
        SHR   R3, R21, 16
        AND   R3, R3, 255
        I2F   R3, R3
        FFMA  R29, R3, R9, R29
        SHR   R3, R22, 16
        AND   R3, R3, 255
        I2F   R3, R3
        FFMA  R29, R3, R11, R29     ; blue
        LDC   R3, c[25]
        ISETP.NE P1, R3, R31
    @P1 BRA   store8                ; early depth, no blending, 3-3-2: straight to the buffer (no alpha, not Phong)
        SHR   R3, R20, 24
        I2F   R3, R3
        FMUL  R30, R3, R7
        SHR   R3, R21, 24
        I2F   R3, R3
        FFMA  R30, R3, R9, R30
        SHR   R3, R22, 24
        I2F   R3, R3
        FFMA  R30, R3, R11, R30     ; alpha
; ---- 5'. Phong shading: the normal and the eye position interpolated, lit at the fragment
        LDC   R3, c[26]
        ISETP.EQ P1, R3, R31
    @P1 BRA   unlit
        LDG   R3, [R5+64]           ; P0.x
        LDG   R4, [R5+76]           ; P1.x
        LDG   R6, [R5+88]           ; P2.x
        FMUL  R16, R3, R7
        FFMA  R16, R4, R9, R16
        FFMA  R16, R6, R11, R16
        LDG   R3, [R5+68]
        LDG   R4, [R5+80]
        LDG   R6, [R5+92]
        FMUL  R17, R3, R7
        FFMA  R17, R4, R9, R17
        FFMA  R17, R6, R11, R17
        LDG   R3, [R5+72]
        LDG   R4, [R5+84]
        LDG   R6, [R5+96]
        FMUL  R18, R3, R7
        FFMA  R18, R4, R9, R18
        FFMA  R18, R6, R11, R18
        FMUL  R16, R16, 255         ; the weights were over 255
        FMUL  R17, R17, 255
        FMUL  R18, R18, 255         ; P, eye space
        LDG   R3, [R5+100]          ; N0.x
        LDG   R4, [R5+112]
        LDG   R6, [R5+124]
        FMUL  R19, R3, R7
        FFMA  R19, R4, R9, R19
        FFMA  R19, R6, R11, R19
        LDG   R3, [R5+104]
        LDG   R4, [R5+116]
        LDG   R6, [R5+128]
        FMUL  R20, R3, R7
        FFMA  R20, R4, R9, R20
        FFMA  R20, R6, R11, R20
        LDG   R3, [R5+108]
        LDG   R4, [R5+120]
        LDG   R6, [R5+132]
        FMUL  R21, R3, R7
        FFMA  R21, R4, R9, R21
        FFMA  R21, R6, R11, R21
        LI    R8, 1.0e-30
        FMUL  R3, R19, R19
        FFMA  R3, R20, R20, R3
        FFMA  R3, R21, R21, R3
        FMAX  R3, R3, R8
        RSQ   R3, R3
        FMUL  R19, R19, R3
        FMUL  R20, R20, R3
        FMUL  R21, R21, R3          ; N, a unit vector
        FMUL  R3, R16, R16
        FFMA  R3, R17, R17, R3
        FFMA  R3, R18, R18, R3
        FMAX  R3, R3, R8
        RSQ   R3, R3
        FMUL  R22, R16, R3
        FMUL  R23, R17, R3
        FMUL  R25, R18, R3
        FSUB  R22, R31, R22
        FSUB  R23, R31, R23
        FSUB  R25, R31, R25         ; V towards the eye ...
        LDC   R3, c[34]
        ISETP.NE P1, R3, R31
    @P1 MOVI  R22, 0                ; ... or (0, 0, 1) for a parallel projection
    @P1 MOVI  R23, 0
    @P1 LI    R25, 1.0
        LDC   R3, c[31]
        FMUL  R12, R27, R3          ; C = Od ka Ia ...
        LDC   R3, c[32]
        FMUL  R13, R28, R3
        LDC   R3, c[33]
        FMUL  R10, R29, R3
        LDC   R5, c[27]             ; the light table
        LDC   R7, c[28]             ; lights left
        ISETP.LE P4, R7, R31
    @P4 BRA   plit
plight: LDG   R3, [R5+0]            ; kind
        LDG   R4, [R5+4]
        LDG   R6, [R5+8]
        LDG   R8, [R5+12]
        ISETP.NE P2, R3, R31        ; distant: L its direction, f_att = 1
    @!P2 FSUB R4, R4, R16           ; point: L = position - P
    @!P2 FSUB R6, R6, R17
    @!P2 FSUB R8, R8, R18
        FMUL  R9, R4, R4
        FFMA  R9, R6, R6, R9
        FFMA  R9, R8, R8, R9        ; d^2
        LI    R3, 1.0e-30
        FMAX  R9, R9, R3
        RSQ   R11, R9               ; 1 / d
        FMUL  R4, R4, R11
        FMUL  R6, R6, R11
        FMUL  R8, R8, R11           ; L
        FMUL  R11, R9, R11          ; d
        LDG   R3, [R5+48]
        FMUL  R9, R3, R9            ; c3 d^2
        LDG   R3, [R5+44]
        FFMA  R9, R3, R11, R9       ; + c2 d
        LDG   R3, [R5+40]
        FADD  R9, R9, R3            ; + c1
        RCP   R9, R9
        FMIN  R9, R9, 1             ; f_att
    @P2 LI    R9, 1.0
        FMUL  R11, R19, R4
        FFMA  R11, R20, R6, R11
        FFMA  R11, R21, R8, R11     ; N.L
        FSETP.GT P3, R11, R31       ; the light is in front
        FADD  R3, R11, R11
        FSUB  R3, R31, R3           ; -2 N.L
        FFMA  R4, R3, R19, R4
        FFMA  R6, R3, R20, R6
        FFMA  R8, R3, R21, R8       ; L - 2 (N.L) N = -R
        FMUL  R4, R4, R22
        FFMA  R4, R6, R23, R4
        FFMA  R4, R8, R25, R4
        FSUB  R4, R31, R4
        FMAX  R4, R4, R31           ; max(R.V, 0)
        FMAX  R11, R11, R31
        FMUL  R11, R11, R9          ; f_att max(N.L, 0)
        LDG   R3, [R5+16]
        FMUL  R3, R3, R11
        FFMA  R12, R3, R27, R12     ; C += Od f_att Ip kd max(N.L, 0)
        LDG   R3, [R5+20]
        FMUL  R3, R3, R11
        FFMA  R13, R3, R28, R13
        LDG   R3, [R5+24]
        FMUL  R3, R3, R11
        FFMA  R10, R3, R29, R10
        LI    R6, 1.0               ; (R.V)^n: n's integer bits by squarings ...
        LI    R11, 1.0e-30
        FMAX  R4, R4, R11
        MOV   R8, R4
        LDC   R3, c[29]
fipow:  AND   R11, R3, 1
        ISETP.NE P5, R11, R31
    @P5 FMUL  R6, R6, R8
        FMUL  R8, R8, R8
        SHR   R3, R3, 1
        ISETP.NE P5, R3, R31
    @P5 BRA   fipow
        MOV   R8, R4                ; ... its fractional bits by square roots
        LDC   R3, c[30]
ffpow:  ISETP.EQ P5, R3, R31
    @P5 BRA   ffdone
        RSQ   R11, R8
        FMUL  R8, R8, R11
        AND   R11, R3, 128
        ISETP.NE P5, R11, R31
    @P5 FMUL  R6, R6, R8
        SHL   R3, R3, 1
        AND   R3, R3, 255
        BRA   ffpow
ffdone: FMUL  R6, R6, R9            ; f_att (R.V)^n
    @!P3 MOVI R6, 0
        LDG   R3, [R5+28]
        FFMA  R12, R3, R6, R12      ; C += f_att Ip ks Cs (R.V)^n
        LDG   R3, [R5+32]
        FFMA  R13, R3, R6, R13
        LDG   R3, [R5+36]
        FFMA  R10, R3, R6, R10
        IADD  R5, R5, 64
        IADD  R7, R7, -1
        ISETP.GT P4, R7, R31
    @P4 BRA   plight
plit:   FMIN  R27, R12, 1           ; the colour, at most 1
        FMIN  R28, R13, 1
        FMIN  R29, R10, 1
unlit:
; ---- 6. late tests, in OpenGL's order
        AND   R3, R24, 1
        ISETP.NE P1, R3, R31
    @P1 BRA   blend                 ; the depth test was early
        AND   R3, R24, 2
        ISETP.EQ P1, R3, R31
    @P1 BRA   stencil
        LDC   R3, c[15]             ; alpha test
        LDC   R4, c[14]
        FSETP.LT P2, R30, R3
        FSETP.EQ P3, R30, R3
        MOVI  R6, 4
    @P2 MOVI  R6, 1
    @P3 MOVI  R6, 2
        AND   R6, R6, R4
        ISETP.EQ P0, R6, R31
    @P0 EXIT
stencil: ISETP.EQ P5, R26, R31      ; P5: the depth test fails
        AND   R3, R24, 4
        ISETP.EQ P1, R3, R31
    @P1 BRA   zwrite
        LDC   R3, c[24]             ; stencil test
        LDC   R4, c[23]
        IMAD  R6, R2, R3, R4
        SHL   R3, R1, 2
        IADD  R6, R6, R3            ; my stencil word
        LDG   R8, [R6+0]            ; s
        LDC   R10, c[17]            ; ref
        LDC   R12, c[18]            ; mask
        AND   R3, R10, R12
        AND   R4, R8, R12
        ISETP.LT P2, R3, R4
        ISETP.EQ P3, R3, R4
        MOVI  R13, 4
    @P2 MOVI  R13, 1
    @P3 MOVI  R13, 2
        LDC   R4, c[16]
        AND   R13, R13, R4
        ISETP.EQ P6, R13, R31       ; P6: the stencil test fails
        LDC   R13, c[22]            ; depth-pass op
    @P5 LDC   R13, c[21]            ; depth-fail op
    @P6 LDC   R13, c[20]            ; stencil-fail op
        MOV   R16, R8               ; 0 keep
        MOVI  R3, 1
        ISETP.EQ P2, R13, R3
    @P2 MOVI  R16, 0                ; 1 zero
        MOVI  R3, 2
        ISETP.EQ P2, R13, R3
    @P2 MOV   R16, R10              ; 2 replace
        MOVI  R3, 3
        ISETP.EQ P2, R13, R3
    @P2 IADD  R16, R8, 1            ; 3 incr
    @P2 IMIN  R16, R16, 255
        MOVI  R3, 4
        ISETP.EQ P2, R13, R3
    @P2 IADD  R16, R8, -1           ; 4 decr
    @P2 IMAX  R16, R16, 0
        MOVI  R3, 5
        ISETP.EQ P2, R13, R3
    @P2 XOR   R16, R8, 255          ; 5 invert
        LDC   R3, c[19]             ; write mask
        AND   R16, R16, R3
        XOR   R3, R3, -1
        AND   R4, R8, R3
        OR    R16, R16, R4
        STG   [R6+0], R16
    @P6 EXIT
zwrite: @P5 EXIT                    ; the depth test failed
        AND   R3, R24, 16
        ISETP.NE P0, R3, R31
    @P0 STG   [R14+0], R15
; ---- 7. blend
blend:  AND   R3, R24, 8
        ISETP.EQ P1, R3, R31
    @P1 BRA   store
        LDC   R3, c[5]
        ISETP.NE P4, R3, R31        ; P4: 32-bit RGBA
        LDC   R3, c[4]
        LDC   R4, c[3]
        IMAD  R6, R2, R3, R4
        SHL   R3, R1, 2
    @!P4 MOV  R3, R1
        IADD  R6, R6, R3            ; my pixel's byte address
        AND   R3, R6, -4            ; the destination's word
        LDG   R8, [R3+0]
        AND   R3, R6, 3
        SHL   R3, R3, 3
    @!P4 SHR  R8, R8, R3            ; an index: its byte
    @!P4 AND  R10, R8, 224
    @!P4 SHR  R10, R10, 5
    @!P4 AND  R12, R8, 28
    @!P4 SHR  R12, R12, 2
    @!P4 AND  R13, R8, 3
    @!P4 LI   R16, 0.14285715       ; 1 / 7
    @!P4 LI   R17, 0.33333334       ; 1 / 3
    @P4  AND  R10, R8, 255
    @P4  SHR  R12, R8, 8
    @P4  AND  R12, R12, 255
    @P4  SHR  R13, R8, 16
    @P4  AND  R13, R13, 255
    @P4  LI   R16, 0.003921569      ; 1 / 255
    @P4  MOV  R17, R16
        I2F   R10, R10
        I2F   R12, R12
        I2F   R13, R13
        FMUL  R10, R10, R16
        FMUL  R12, R12, R16
        FMUL  R13, R13, R17         ; the destination's colour
        FSUB  R27, R27, R10
        FFMA  R27, R30, R27, R10    ; a src + (1 - a) dst
        FSUB  R28, R28, R12
        FFMA  R28, R30, R28, R12
        FSUB  R29, R29, R13
        FFMA  R29, R30, R29, R13
; ---- 8. the frame buffer
store:  LDC   R3, c[5]
        ISETP.NE P4, R3, R31
    @P4 BRA   rgba
store8: LDC   R3, c[4]
        LDC   R4, c[3]
        IMAD  R6, R2, R3, R4
        IADD  R6, R6, R1            ; my pixel's byte address
        LI    R12, 0.5
        FMUL  R27, R27, 7
        FADD  R27, R27, R12
        F2I   R27, R27
        IMIN  R27, R27, 7
        FMUL  R28, R28, 7
        FADD  R28, R28, R12
        F2I   R28, R28
        IMIN  R28, R28, 7
        FMUL  R29, R29, 3
        FADD  R29, R29, R12
        F2I   R29, R29
        IMIN  R29, R29, 3
        SHL   R27, R27, 5
        SHL   R28, R28, 2
        OR    R27, R27, R28
        OR    R27, R27, R29
        STB   [R6+0], R27           ; the 3-3-2 index
        EXIT
rgba:   LDC   R3, c[4]
        LDC   R4, c[3]
        IMAD  R6, R2, R3, R4
        SHL   R3, R1, 2
        IADD  R6, R6, R3
        LI    R12, 0.5
        FMUL  R27, R27, 255
        FADD  R27, R27, R12
        F2I   R27, R27
        IMIN  R27, R27, 255
        FMUL  R28, R28, 255
        FADD  R28, R28, R12
        F2I   R28, R28
        IMIN  R28, R28, 255
        FMUL  R29, R29, 255
        FADD  R29, R29, R12
        F2I   R29, R29
        IMIN  R29, R29, 255
        FMUL  R30, R30, 255
        FADD  R30, R30, R12
        F2I   R30, R30
        IMIN  R30, R30, 255
        SHL   R28, R28, 8
        SHL   R29, R29, 16
        SHL   R30, R30, 24
        OR    R27, R27, R28
        OR    R27, R27, R29
        OR    R27, R27, R30
        STG   [R6+0], R27
        EXIT
