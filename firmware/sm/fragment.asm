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
; Triangle record (16 words, 15 used): +0 (a_i | b_i << 16, C_i) for edges 0, 1, 2 (a_i, b_i 16-bit signed:
;   w_i = 16 (a_i px + b_i py) + C_i), +24 zA zB zC, +36 1/W0 1/W1 1/W2, +48 the corners' colours,
;   8 bits each: r | g << 8 | b << 16 | a << 24 (one load per corner: a load costs the simulated
;   SM far more than the shifts that unpack it).
; Quad (1 word): triangle << 20 | y << 10 | x, the quad's coordinates (its top-left pixel / 2).
; Parameters: c[0] lanes (4 x quads), c[1] quads' byte address, c[2] triangles' byte address,
;   c[3] colour buffer's byte address (pixel 0, 0), c[4] its bytes per row, c[5] format (0: 3-3-2,
;   1: RGBA), c[6] depth buffer's byte address, c[7] its bytes per row, c[8] scissor x, c[9] width,
;   c[10] y, c[11] height, c[12] flags (1 early depth, 2 alpha test, 4 stencil test, 8 blend,
;   16 depth write), c[13] depth function, c[14] alpha function, c[15] alpha reference (float),
;   c[16] stencil function, c[17] reference, c[18] compare mask, c[19] write mask, c[20] fail op,
;   c[21] depth-fail op, c[22] depth-pass op, c[23] stencil buffer's byte address (words),
;   c[24] its bytes per row.

        S2R   R0, SR_GTID
        LDC   R1, c[0]
        ISETP.GE P0, R0, R1
    @P0 EXIT                        ; threads past the last quad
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
        SHR   R5, R6, 20            ; my triangle
; ---- 1. scissor
        LDC   R3, c[8]
        ISUB  R3, R1, R3
        LDC   R4, c[9]
        ISETP.GE.U P0, R3, R4
    @P0 EXIT
        LDC   R3, c[10]
        ISUB  R3, R2, R3
        LDC   R4, c[11]
        ISETP.GE.U P0, R3, R4
    @P0 EXIT
; ---- 2. coverage: the edge functions
        SHL   R5, R5, 6
        LDC   R3, c[2]
        IADD  R5, R5, R3            ; my triangle's record
        LDG   R6, [R5+0]            ; a0 | b0 << 16
        LDG   R8, [R5+4]            ; C0
        LDG   R7, [R5+8]
        LDG   R9, [R5+12]
        LDG   R11, [R5+16]
        LDG   R10, [R5+20]
        SHL   R3, R6, 16
        SRA   R3, R3, 16
        SRA   R6, R6, 16
        IMUL  R3, R3, R1
        IMAD  R3, R6, R2, R3
        SHL   R3, R3, 4
        IADD  R8, R8, R3            ; w0 = 16 (a0 px + b0 py) + C0
        SHL   R3, R7, 16
        SRA   R3, R3, 16
        SRA   R7, R7, 16
        IMUL  R3, R3, R1
        IMAD  R3, R7, R2, R3
        SHL   R3, R3, 4
        IADD  R9, R9, R3            ; w1
        SHL   R3, R11, 16
        SRA   R3, R3, 16
        SRA   R11, R11, 16
        IMUL  R3, R3, R1
        IMAD  R3, R11, R2, R3
        SHL   R3, R3, 4
        IADD  R10, R10, R3          ; w2
        OR    R3, R8, R9
        OR    R3, R3, R10
        ISETP.LT P0, R3, R31
    @P0 EXIT                        ; outside an edge: no fragment
; ---- 3. depth
        LDG   R11, [R5+24]
        LDG   R12, [R5+28]
        LDG   R13, [R5+32]
        LDC   R3, c[7]
        LDC   R4, c[6]
        IMAD  R14, R2, R3, R4
        SHL   R3, R1, 2
        IADD  R14, R14, R3          ; my depth word
        LDG   R15, [R14+0]          ; d
        IMAD  R13, R12, R2, R13
        IMAD  R13, R11, R1, R13
        SRA   R13, R13, 6
        IMAX  R13, R13, R31
        LI    R12, 16777215
        IMIN  R13, R13, R12         ; z
        LDC   R16, c[12]            ; flags
        LDC   R17, c[13]            ; depth function
        AND   R3, R16, 1
        ISETP.EQ P1, R3, R31
    @P1 BRA   shade                 ; the tests come after shading
; ---- 4. early depth test
        ISETP.LT P2, R13, R15
        ISETP.EQ P3, R13, R15
        MOVI  R3, 4
    @P2 MOVI  R3, 1
    @P3 MOVI  R3, 2
        AND   R3, R3, R17
        ISETP.EQ P0, R3, R31
    @P0 EXIT                        ; hidden: never shaded
        AND   R3, R16, 16
        ISETP.NE P0, R3, R31
    @P0 STG   [R14+0], R13
; ---- 5. perspective-correct colour and alpha from the corners' 8-bit RGBA
shade:  I2F   R8, R8
        I2F   R9, R9
        I2F   R10, R10
        LDG   R3, [R5+36]           ; 1 / W0
        LDG   R4, [R5+40]
        LDG   R6, [R5+44]
        LDG   R11, [R5+48]          ; corner 0: r | g << 8 | b << 16 | a << 24
        LDG   R12, [R5+52]
        LDG   R18, [R5+56]
        FMUL  R8, R8, R3
        FMUL  R9, R9, R4
        FMUL  R10, R10, R6          ; w_i / W_i
        FADD  R7, R8, R9
        FADD  R7, R7, R10
        RCP   R7, R7
        LI    R3, 0.003921569       ; 1 / 255
        FMUL  R7, R7, R3
        FMUL  R8, R8, R7
        FMUL  R9, R9, R7
        FMUL  R10, R10, R7          ; the weights, over 255
        AND   R3, R11, 255
        I2F   R3, R3
        FMUL  R19, R3, R8
        AND   R3, R12, 255
        I2F   R3, R3
        FFMA  R19, R3, R9, R19
        AND   R3, R18, 255
        I2F   R3, R3
        FFMA  R19, R3, R10, R19     ; red
        SHR   R3, R11, 8
        AND   R3, R3, 255
        I2F   R3, R3
        FMUL  R20, R3, R8
        SHR   R3, R12, 8
        AND   R3, R3, 255
        I2F   R3, R3
        FFMA  R20, R3, R9, R20
        SHR   R3, R18, 8
        AND   R3, R3, 255
        I2F   R3, R3
        FFMA  R20, R3, R10, R20     ; green
        SHR   R3, R11, 16
        AND   R3, R3, 255
        I2F   R3, R3
        FMUL  R21, R3, R8
        SHR   R3, R12, 16
        AND   R3, R3, 255
        I2F   R3, R3
        FFMA  R21, R3, R9, R21
        SHR   R3, R18, 16
        AND   R3, R3, 255
        I2F   R3, R3
        FFMA  R21, R3, R10, R21     ; blue
        SHR   R3, R11, 24
        I2F   R3, R3
        FMUL  R22, R3, R8
        SHR   R3, R12, 24
        I2F   R3, R3
        FFMA  R22, R3, R9, R22
        SHR   R3, R18, 24
        I2F   R3, R3
        FFMA  R22, R3, R10, R22     ; alpha
; ---- 6. late tests, in OpenGL's order
tests:  AND   R3, R16, 1
        ISETP.NE P1, R3, R31
    @P1 BRA   blend                 ; the depth test was early
        AND   R3, R16, 2
        ISETP.EQ P1, R3, R31
    @P1 BRA   stencil
        LDC   R3, c[15]             ; alpha test
        LDC   R4, c[14]
        FSETP.LT P2, R22, R3
        FSETP.EQ P3, R22, R3
        MOVI  R6, 4
    @P2 MOVI  R6, 1
    @P3 MOVI  R6, 2
        AND   R6, R6, R4
        ISETP.EQ P0, R6, R31
    @P0 EXIT
stencil: ISETP.LT P2, R13, R15      ; the depth test's verdict (P5: fails)
        ISETP.EQ P3, R13, R15
        MOVI  R3, 4
    @P2 MOVI  R3, 1
    @P3 MOVI  R3, 2
        AND   R3, R3, R17
        ISETP.EQ P5, R3, R31
        AND   R3, R16, 4
        ISETP.EQ P1, R3, R31
    @P1 BRA   zwrite
        LDC   R3, c[24]             ; stencil test
        LDC   R4, c[23]
        IMAD  R23, R2, R3, R4
        SHL   R3, R1, 2
        IADD  R23, R23, R3          ; my stencil word
        LDG   R24, [R23+0]          ; s
        LDC   R25, c[17]            ; ref
        LDC   R26, c[18]            ; mask
        AND   R3, R25, R26
        AND   R4, R24, R26
        ISETP.LT P2, R3, R4
        ISETP.EQ P3, R3, R4
        MOVI  R6, 4
    @P2 MOVI  R6, 1
    @P3 MOVI  R6, 2
        LDC   R4, c[16]
        AND   R6, R6, R4
        ISETP.EQ P6, R6, R31        ; P6: the stencil test fails
        LDC   R27, c[22]            ; depth-pass op
    @P5 LDC   R27, c[21]            ; depth-fail op
    @P6 LDC   R27, c[20]            ; stencil-fail op
        MOV   R28, R24              ; 0 keep
        MOVI  R3, 1
        ISETP.EQ P2, R27, R3
    @P2 MOVI  R28, 0                ; 1 zero
        MOVI  R3, 2
        ISETP.EQ P2, R27, R3
    @P2 MOV   R28, R25              ; 2 replace
        MOVI  R3, 3
        ISETP.EQ P2, R27, R3
    @P2 IADD  R28, R24, 1           ; 3 incr
    @P2 IMIN  R28, R28, 255
        MOVI  R3, 4
        ISETP.EQ P2, R27, R3
    @P2 IADD  R28, R24, -1          ; 4 decr
    @P2 IMAX  R28, R28, 0
        MOVI  R3, 5
        ISETP.EQ P2, R27, R3
    @P2 XOR   R28, R24, 255         ; 5 invert
        LDC   R3, c[19]             ; write mask
        AND   R28, R28, R3
        XOR   R3, R3, -1
        AND   R4, R24, R3
        OR    R28, R28, R4
        STG   [R23+0], R28
    @P6 EXIT
zwrite: @P5 EXIT                    ; the depth test failed
        AND   R3, R16, 16
        ISETP.NE P0, R3, R31
    @P0 STG   [R14+0], R13
; ---- 7. blend
blend:  LDC   R29, c[5]             ; format
        LDC   R3, c[4]
        LDC   R4, c[3]
        IMAD  R30, R2, R3, R4       ; my colour row
        ISETP.NE P4, R29, R31       ; P4: 32-bit RGBA
        SHL   R3, R1, 2
    @!P4 MOV  R3, R1
        IADD  R30, R30, R3          ; my pixel's byte address
        AND   R3, R16, 8
        ISETP.EQ P1, R3, R31
    @P1 BRA   store
        AND   R3, R30, -4           ; the destination's word
        LDG   R6, [R3+0]
        AND   R3, R30, 3
        SHL   R3, R3, 3
    @!P4 SHR  R6, R6, R3            ; an index: its byte
    @!P4 AND  R7, R6, 224
    @!P4 SHR  R7, R7, 5
    @!P4 AND  R8, R6, 28
    @!P4 SHR  R8, R8, 2
    @!P4 AND  R9, R6, 3
    @!P4 LI   R10, 0.14285715       ; 1 / 7
    @!P4 LI   R11, 0.33333334       ; 1 / 3
    @P4  AND  R7, R6, 255
    @P4  SHR  R8, R6, 8
    @P4  AND  R8, R8, 255
    @P4  SHR  R9, R6, 16
    @P4  AND  R9, R9, 255
    @P4  LI   R10, 0.003921569      ; 1 / 255
    @P4  MOV  R11, R10
        I2F   R7, R7
        I2F   R8, R8
        I2F   R9, R9
        FMUL  R7, R7, R10
        FMUL  R8, R8, R10
        FMUL  R9, R9, R11           ; the destination's colour
        FSUB  R19, R19, R7
        FFMA  R19, R22, R19, R7     ; a src + (1 - a) dst
        FSUB  R20, R20, R8
        FFMA  R20, R22, R20, R8
        FSUB  R21, R21, R9
        FFMA  R21, R22, R21, R9
; ---- 8. the frame buffer
store:  LI    R12, 0.5
    @P4 BRA   rgba
        FMUL  R19, R19, 7
        FADD  R19, R19, R12
        F2I   R19, R19
        IMIN  R19, R19, 7
        FMUL  R20, R20, 7
        FADD  R20, R20, R12
        F2I   R20, R20
        IMIN  R20, R20, 7
        FMUL  R21, R21, 3
        FADD  R21, R21, R12
        F2I   R21, R21
        IMIN  R21, R21, 3
        SHL   R19, R19, 5
        SHL   R20, R20, 2
        OR    R19, R19, R20
        OR    R19, R19, R21
        STB   [R30+0], R19          ; the 3-3-2 index
        EXIT
rgba:   FMUL  R19, R19, 255
        FADD  R19, R19, R12
        F2I   R19, R19
        IMIN  R19, R19, 255
        FMUL  R20, R20, 255
        FADD  R20, R20, R12
        F2I   R20, R20
        IMIN  R20, R20, 255
        FMUL  R21, R21, 255
        FADD  R21, R21, R12
        F2I   R21, R21
        IMIN  R21, R21, 255
        FMUL  R22, R22, 255
        FADD  R22, R22, R12
        F2I   R22, R22
        IMIN  R22, R22, 255
        SHL   R20, R20, 8
        SHL   R21, R21, 16
        SHL   R22, R22, 24
        OR    R19, R19, R20
        OR    R19, R19, R21
        OR    R19, R19, R22
        STG   [R30+0], R19
        EXIT
