; vertex.asm -- the per-vertex operations of the 3-D pipeline: one thread per vertex.
;
; Transforms each vertex by the model-view-projection matrix (clip coordinates) and the
; model-view matrix (eye coordinates), its normal by the normal matrix (the inverse transpose
; of the model-view's 3x3) and normalises it, then lights it (ambient + Lambert + Phong, the
; formula of firmware.pipeline3d.lighting, Foley-van Dam eq. 16.14) as two RGB factors:
;
;   D = ka Ia + sum over lights f_att Ip kd max(N.L, 0)          (multiplies the object colour)
;   S = sum over lights f_att Ip ks Cs max(R.V, 0)^n  [N.L > 0]   (added to it)
;
; so the colour of a corner with object colour Od is min(Od D + S, 1) (primitive assembly on
; the controller applies each face's colour: a vertex is shared by faces of different colours).
; Flat shading runs the same kernel once per face, on its centroid and face normal.
;
; Inputs: six float arrays x, y, z, nx, ny, nz (object space), ``stride`` bytes apart.
; Outputs: sixteen float arrays, ``stride`` bytes apart: clip x y z w, eye x y z, D r g b, S r g b,
; the unit normal in eye space x y z.
; x^n without a power instruction: n's integer part by repeated squaring (its bits), its first
; eight fractional bits by repeated square roots (y RSQ(y)), multiplied in where n has a 1.
;
; Parameters: c[0] vertices, c[1] inputs' byte address, c[2] outputs' byte address, c[3] stride,
;   c[4] 1: parallel projection (V = (0, 0, 1)), c[5] lights, c[6] n's integer part,
;   c[7] n's fractional bits (bit 7 = 1/2 ... bit 0 = 1/256), c[8..23] MVP (row-major),
;   c[24..35] model-view rows 0..2, c[36..44] normal matrix (row-major), c[45..47] ka Ia (rgb),
;   c[48] the light table's byte address.  A light is 16 words: +0 kind (0 point, 1 distant),
;   +4 position (eye space) or unit direction towards the light, +16 Ip kd (rgb),
;   +28 Ip ks Cs (rgb), +40 attenuation c1 c2 c3 (point lights).

        S2R   R0, SR_GTID
        LDC   R1, c[0]
        ISETP.GE P0, R0, R1
    @P0 EXIT                        ; threads past the last vertex
        SHL   R0, R0, 2             ; my word in every array
        LDC   R1, c[1]
        IADD  R1, R1, R0
        LDC   R2, c[3]              ; stride between arrays
        LDG   R3, [R1+0]            ; x
        IADD  R1, R1, R2
        LDG   R4, [R1+0]            ; y
        IADD  R1, R1, R2
        LDG   R5, [R1+0]            ; z
        IADD  R1, R1, R2
        LDG   R6, [R1+0]            ; nx
        IADD  R1, R1, R2
        LDG   R7, [R1+0]            ; ny
        IADD  R1, R1, R2
        LDG   R8, [R1+0]            ; nz
        LDC   R1, c[2]
        IADD  R1, R1, R0            ; my word of the first output array
        MOVI  R0, 0                 ; zero (integer 0 and float +0.0)
; ---- clip = MVP [x y z 1], row by row
        LDC   R9, c[8]
        LDC   R10, c[9]
        LDC   R11, c[10]
        LDC   R12, c[11]
        FFMA  R12, R9, R3, R12
        FFMA  R12, R10, R4, R12
        FFMA  R12, R11, R5, R12
        STG   [R1+0], R12           ; clip x
        IADD  R1, R1, R2
        LDC   R9, c[12]
        LDC   R10, c[13]
        LDC   R11, c[14]
        LDC   R12, c[15]
        FFMA  R12, R9, R3, R12
        FFMA  R12, R10, R4, R12
        FFMA  R12, R11, R5, R12
        STG   [R1+0], R12           ; clip y
        IADD  R1, R1, R2
        LDC   R9, c[16]
        LDC   R10, c[17]
        LDC   R11, c[18]
        LDC   R12, c[19]
        FFMA  R12, R9, R3, R12
        FFMA  R12, R10, R4, R12
        FFMA  R12, R11, R5, R12
        STG   [R1+0], R12           ; clip z
        IADD  R1, R1, R2
        LDC   R9, c[20]
        LDC   R10, c[21]
        LDC   R11, c[22]
        LDC   R12, c[23]
        FFMA  R12, R9, R3, R12
        FFMA  R12, R10, R4, R12
        FFMA  R12, R11, R5, R12
        STG   [R1+0], R12           ; clip w
        IADD  R1, R1, R2
; ---- eye = MV [x y z 1]
        LDC   R9, c[24]
        LDC   R10, c[25]
        LDC   R11, c[26]
        LDC   R13, c[27]
        FFMA  R13, R9, R3, R13
        FFMA  R13, R10, R4, R13
        FFMA  R13, R11, R5, R13     ; eye x
        LDC   R9, c[28]
        LDC   R10, c[29]
        LDC   R11, c[30]
        LDC   R14, c[31]
        FFMA  R14, R9, R3, R14
        FFMA  R14, R10, R4, R14
        FFMA  R14, R11, R5, R14     ; eye y
        LDC   R9, c[32]
        LDC   R10, c[33]
        LDC   R11, c[34]
        LDC   R15, c[35]
        FFMA  R15, R9, R3, R15
        FFMA  R15, R10, R4, R15
        FFMA  R15, R11, R5, R15     ; eye z
        STG   [R1+0], R13
        IADD  R1, R1, R2
        STG   [R1+0], R14
        IADD  R1, R1, R2
        STG   [R1+0], R15
        IADD  R1, R1, R2
; ---- N = normalise(NM n)
        LDC   R9, c[36]
        LDC   R10, c[37]
        LDC   R11, c[38]
        FMUL  R16, R9, R6
        FFMA  R16, R10, R7, R16
        FFMA  R16, R11, R8, R16
        LDC   R9, c[39]
        LDC   R10, c[40]
        LDC   R11, c[41]
        FMUL  R17, R9, R6
        FFMA  R17, R10, R7, R17
        FFMA  R17, R11, R8, R17
        LDC   R9, c[42]
        LDC   R10, c[43]
        LDC   R11, c[44]
        FMUL  R18, R9, R6
        FFMA  R18, R10, R7, R18
        FFMA  R18, R11, R8, R18
        LI    R23, 1.0e-30          ; keeps RSQ away from 0 (a zero vector stays zero)
        FMUL  R19, R16, R16
        FFMA  R19, R17, R17, R19
        FFMA  R19, R18, R18, R19
        FMAX  R19, R19, R23
        RSQ   R19, R19
        FMUL  R16, R16, R19
        FMUL  R17, R17, R19
        FMUL  R18, R18, R19
; ---- V: towards the eye (at the origin), or (0, 0, 1) for a parallel projection
        FMUL  R19, R13, R13
        FFMA  R19, R14, R14, R19
        FFMA  R19, R15, R15, R19
        FMAX  R19, R19, R23
        RSQ   R19, R19
        FMUL  R20, R13, R19
        FMUL  R21, R14, R19
        FMUL  R22, R15, R19
        FSUB  R20, R0, R20
        FSUB  R21, R0, R21
        FSUB  R22, R0, R22
        LDC   R3, c[4]
        ISETP.NE P1, R3, R0
    @P1 MOVI  R20, 0
    @P1 MOVI  R21, 0
    @P1 LI    R22, 1.0
; ---- D = ka Ia, S = 0, then each light
        LDC   R24, c[45]
        LDC   R25, c[46]
        LDC   R26, c[47]
        MOVI  R27, 0
        MOVI  R28, 0
        MOVI  R29, 0
        LDC   R30, c[48]            ; this light's record
        LDC   R31, c[5]             ; lights left
        ISETP.LE P4, R31, R0
    @P4 BRA   lit
light:  LDG   R3, [R30+0]           ; kind
        LDG   R4, [R30+4]
        LDG   R5, [R30+8]
        LDG   R6, [R30+12]
        ISETP.NE P2, R3, R0         ; a distant light: L is its direction, f_att = 1
    @!P2 FSUB R4, R4, R13           ; a point light: L = position - P
    @!P2 FSUB R5, R5, R14
    @!P2 FSUB R6, R6, R15
        FMUL  R7, R4, R4
        FFMA  R7, R5, R5, R7
        FFMA  R7, R6, R6, R7        ; d^2
        FMAX  R7, R7, R23
        RSQ   R8, R7                ; 1 / d
        FMUL  R4, R4, R8
        FMUL  R5, R5, R8
        FMUL  R6, R6, R8            ; L, a unit vector
        FMUL  R9, R7, R8            ; d
        LDG   R10, [R30+40]
        LDG   R11, [R30+44]
        LDG   R12, [R30+48]
        FFMA  R10, R11, R9, R10
        FFMA  R10, R12, R7, R10     ; c1 + c2 d + c3 d^2
        RCP   R10, R10
        FMIN  R10, R10, 1           ; f_att = min(1, 1 / (c1 + c2 d + c3 d^2))
    @P2 LI    R10, 1.0
        FMUL  R11, R16, R4
        FFMA  R11, R17, R5, R11
        FFMA  R11, R18, R6, R11     ; N.L
        FADD  R12, R11, R11         ; 2 N.L
        FMUL  R7, R12, R16
        FSUB  R4, R7, R4
        FMUL  R7, R12, R17
        FSUB  R5, R7, R5
        FMUL  R7, R12, R18
        FSUB  R6, R7, R6            ; R = 2 (N.L) N - L
        FMUL  R7, R4, R20
        FFMA  R7, R5, R21, R7
        FFMA  R7, R6, R22, R7
        FMAX  R7, R7, R0            ; max(R.V, 0)
; ---- R8 = (R.V)^n
        FMAX  R9, R7, R23
        LI    R8, 1.0
        LDC   R12, c[6]
ipow:   AND   R3, R12, 1
        ISETP.NE P5, R3, R0
    @P5 FMUL  R8, R8, R9            ; a 1 bit of n's integer part: times x^(2^k)
        FMUL  R9, R9, R9
        SHR   R12, R12, 1
        ISETP.NE P5, R12, R0
    @P5 BRA   ipow
        FMAX  R9, R7, R23
        LDC   R12, c[7]
fpow:   ISETP.EQ P5, R12, R0
    @P5 BRA   fdone
        RSQ   R3, R9
        FMUL  R9, R9, R3            ; x^(2^-k)
        AND   R3, R12, 128
        ISETP.NE P5, R3, R0
    @P5 FMUL  R8, R8, R9
        SHL   R12, R12, 1
        AND   R12, R12, 255
        BRA   fpow
fdone:  FSETP.GT P3, R11, R0        ; the light is in front of the surface
    @!P3 MOVI R8, 0                 ; no highlight from behind
        FMAX  R11, R11, R0
        FMUL  R11, R11, R10         ; f_att max(N.L, 0)
        FMUL  R8, R8, R10           ; f_att (R.V)^n
        LDG   R3, [R30+16]
        LDG   R4, [R30+20]
        LDG   R5, [R30+24]
        FFMA  R24, R11, R3, R24
        FFMA  R25, R11, R4, R25
        FFMA  R26, R11, R5, R26
        LDG   R3, [R30+28]
        LDG   R4, [R30+32]
        LDG   R5, [R30+36]
        FFMA  R27, R8, R3, R27
        FFMA  R28, R8, R4, R28
        FFMA  R29, R8, R5, R29
        IADD  R30, R30, 64
        IADD  R31, R31, -1
        ISETP.GT P4, R31, R0
    @P4 BRA   light
lit:    STG   [R1+0], R24
        IADD  R1, R1, R2
        STG   [R1+0], R25
        IADD  R1, R1, R2
        STG   [R1+0], R26
        IADD  R1, R1, R2
        STG   [R1+0], R27
        IADD  R1, R1, R2
        STG   [R1+0], R28
        IADD  R1, R1, R2
        STG   [R1+0], R29
        IADD  R1, R1, R2
        STG   [R1+0], R16           ; the unit normal, eye space (for Phong shading)
        IADD  R1, R1, R2
        STG   [R1+0], R17
        IADD  R1, R1, R2
        STG   [R1+0], R18
        EXIT
