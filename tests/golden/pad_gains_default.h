#ifndef PAD_GAINS_H
#define PAD_GAINS_H

/*
 * GENERATED FILE - DO NOT EDIT.
 * Written by pad-design 0.1.0; regenerate it with the command below.
 *
 * command:        pad-design tune --bandwidth 13Hz --header pad_gains.h
 * parameter set:  pad7344, SHA-256 5e16d40cb8956ad81e16517217ae955d9776a8250f4920cd3e6051775758364f
 * target:         bandwidth 13 Hz, fs 4000 Hz, Ts 0.00025 s
 * discretisation: plant ZOH at Ts with 1 sample(s) delay, at 0 Hz electric; integrator backward Euler
 * achieved:       crossover 13 Hz, PM 77.9997111 deg, GM 32.2394348 dB at 188.976283 Hz,
 *                 Ms 1.14844944, settling time 0.0375 s
 * verified:       PASS over 0-500 Hz electric (6 points); worst 0 Hz: PM 78.0 deg, GM 32.2 dB, Ms 1.15
 *
 * Types for a TI C2000 (C28x): int is 16 bits there, so counts and Q values are
 * int32_t/uint32_t (L literals); double may be 64-bit, so every float constant has
 * an f suffix and is printed with %.9g, which reads back as the same float32.
 * The reference controller matches Python bit for bit only when the compiler
 * does not contract a*b + c into an FMA: build it with -ffp-contract=off
 * (arm-none-eabi-gcc contracts by default; TI cl2000: --fp_mode=strict).
 *
 * The firmware must define PAD_FIRMWARE_LOOP_HZ (its loop rate, integer Hz),
 * PAD_FIRMWARE_ENCODER_CPR, PAD_FIRMWARE_COUNTER_BITS and PAD_FIRMWARE_DELAY_SAMPLES
 * before including this file.
 */

/* ---- identity ---------------------------------------------------------- */

/** pad-design version that wrote this */
#define PAD_GAINS_TOOL_VERSION "0.1.0"
/** SHA-256 of the canonical parameter set (PadParams.sha256()) */
#define PAD_GAINS_PARAMS_SHA256 "5e16d40cb8956ad81e16517217ae955d9776a8250f4920cd3e6051775758364f"
/** number format of the loop constants */
#define PAD_GAINS_FORMAT "float"
/** 1: every criterion held at every grid speed; 0: written with --allow-unverified */
#define PAD_GAINS_VERIFIED 1
/** electric speeds the loop was verified at */
#define PAD_VERIFIED_GRID_POINTS 6
/** those speeds, electric [Hz], as a float initialiser */
#define PAD_VERIFIED_GRID_HZ { 0.0f, 100.0f, 200.0f, 300.0f, 400.0f, 500.0f }
/** the grid's top, electric [Hz] (the reference's clamp, PAD_OMEGA_REF_MAX_RAD_S, adds tune's step test) */
#define PAD_VERIFIED_TOP_HZ 500.0f
/** criterion: phase margin at least [deg], at every grid speed */
#define PAD_VERIFIED_PM_MIN_DEG 45.0f
/** criterion: gain margin at least [dB], at every grid speed */
#define PAD_VERIFIED_GM_MIN_DB 6.0f
/** criterion: peak sensitivity Ms at most [1], at every grid speed */
#define PAD_VERIFIED_MS_MAX 2.0f
/** CRC-32 (zlib) of this file without this line; report it over telemetry */
#define PAD_GAINS_CRC32 0x6F89E269UL

/* ---- loop rate, and the firmware's own (build fails on a mismatch) ----- */

/** control loop sample rate fs [Hz] */
#define PAD_FS_HZ 4000.0f
/** sample time Ts = 1/fs [s] */
#define PAD_TS_S 0.000250000012f
/** fs in mHz, integer, for the #if check */
#define PAD_GAINS_LOOP_MILLIHZ 4000000L
#if !defined(PAD_FIRMWARE_LOOP_HZ)
#error "pad_gains.h: define PAD_FIRMWARE_LOOP_HZ (the firmware's loop rate in Hz) before including it"
#elif (PAD_FIRMWARE_LOOP_HZ) * 1000L != PAD_GAINS_LOOP_MILLIHZ
#error "pad_gains.h: PAD_FIRMWARE_LOOP_HZ disagrees with the 4000 Hz these gains were tuned for; regenerate the header"
#endif
#if defined(PAD_FIRMWARE_Q_BITS)
#error "pad_gains.h: this header is float; the firmware uses Q format PAD_FIRMWARE_Q_BITS (regenerate with --format qN)"
#endif

/* ---- tuning results (for telemetry and checks; not used by the loop) --- */

/** target bandwidth of the tuning [Hz] */
#define PAD_TARGET_BANDWIDTH_HZ 13.0f
/** achieved gain crossover of the discrete loop [Hz] */
#define PAD_CROSSOVER_HZ 13.0f
/** phase margin [deg] */
#define PAD_PHASE_MARGIN_DEG 77.9997101f
/** gain margin [dB] */
#define PAD_GAIN_MARGIN_DB 32.2394333f
/** frequency of the gain margin (phase crossover) [Hz] */
#define PAD_GAIN_MARGIN_FREQ_HZ 188.976288f
/** peak sensitivity Ms = max |1/(1+L)| [1] */
#define PAD_SENSITIVITY_PEAK 1.14844942f
/** settling time of the speed step response [s] */
#define PAD_SETTLING_TIME_S 0.0375000015f

/* ---- speed controller (paper sec. IV-B): V_q = Kp*e + I, e = Omega_ref - Omega_meas --- */

/** continuous integral gain Ki: V_q = Ki * integral(e dt) [V/rad] */
#define PAD_KI_V_PER_RAD 34.11763f
/** proportional gain Kp: V_q = Kp*e + I (0 for the integral-only controller) [V*s/rad] */
#define PAD_KP_V_S_PER_RAD 0.0f
/** per-sample integral gain Ki*Ts, what the loop uses: I[n] = I[n-1] + Ki*Ts*e[n] [V*s/rad] */
#define PAD_KI_TS_V_S_PER_RAD 0.00852940697f
/** integrator form: backward Euler, I[n] = I[n-1] + Ki*Ts*e[n], C(z) = Kp + Ki*Ts*z/(z-1) */
#define PAD_INTEGRATOR_FORM_BACKWARD_EULER 1
/** anti-windup: I clamped to [-VQ_LIMIT - Kp*e, VQ_LIMIT - Kp*e] every sample */
#define PAD_ANTI_WINDUP_CLAMPING 1

/* ---- voltages and limits ----------------------------------------------- */

/** d-axis voltage set-point V_d (peak) [V] */
#define PAD_VD_V 10.0f
/** amplifier limit per channel, peak; V_x and V_y clipped to +-this [V] */
#define PAD_V_LIMIT_V 50.0f
/** limit of |V_q|, also the integrator clamp: I in [-lim - Kp*e, lim - Kp*e]; sqrt(V_LIMIT^2 - V_D^2), so |V| <= V_LIMIT [V] */
#define PAD_VQ_LIMIT_V 48.9897957f
/** integrator clamp (with Kp = 0 the integrator is V_q itself) [V] */
#define PAD_INTEGRATOR_LIMIT_V PAD_VQ_LIMIT_V
/** limiting strategy: keep V_d, limit V_q to the circle */
#define PAD_LIMIT_STRATEGY_CIRCLE 1

/* ---- V_d schedule: V_d = table(|delta counts|, |V_q|), bilinear (pad_controller.c) --- */

/** 1: V_d from the table below at each step; 0: the constant PAD_VD_V */
#define PAD_VD_SCHEDULE 0
#if defined(PAD_FIRMWARE_VD_SCHEDULE) && (PAD_FIRMWARE_VD_SCHEDULE) != PAD_VD_SCHEDULE
#error "pad_gains.h: PAD_FIRMWARE_VD_SCHEDULE disagrees with this header's V_d schedule; regenerate it (pad-design tune --vd-schedule) or change the firmware"
#endif

/* ---- encoder and electric angle (alpha = k*theta) ---------------------- */

/** gear ratio k: electric revolutions per shaft revolution */
#define PAD_GEAR_RATIO 178L
/** encoder counts per shaft revolution after quadrature decoding (CPR) */
#define PAD_ENCODER_COUNTS_PER_REV 40000L
/** +1: the counter counts up as the shaft turns forward; -1: down (check it: a positive V_q must turn the shaft forward) */
#define PAD_ENCODER_DIRECTION 1
/** width of the position counter; a free-running counter wraps at 2^bits */
#define PAD_COUNTER_BITS 32L
/** 0: the counter runs free; N: it counts 0 .. N-1 (eQEP QPOSMAX = N-1) */
#define PAD_COUNTER_MODULUS 0UL
/** a count increment larger than this in one sample latches PAD_FAULT_ENCODER_JUMP (2 x the verified top count rate + 2, at most one electric turn) */
#define PAD_MAX_DELTA_COUNTS 70L
/** so does a count increment that differs from the last by more than this: 1.5 x what the limit's torque plus the rated load can do to the inertia in a sample, + 2 */
#define PAD_MAX_DELTA_CHANGE_COUNTS 79L

/* ---- faults and the verified range ------------------------------------- */

/** fault reaction: V_d held along the angle latched with the fault, V_q = 0, so that the ring keeps the gear as a detent (0: every output 0, which drops a hanging load) [V] */
#define PAD_FAULT_HOLD_V 50.0f
/** the speed reference is clamped to +-this: the top of the verified speed range [rad/s] */
#define PAD_OMEGA_REF_MAX_RAD_S 21.1792755f
/** stuck encoder: counted only while |I| exceeds this (twice the Coulomb breakaway V_q) [V] */
#define PAD_STUCK_VQ_V 1.61964381f
/** stuck encoder: counted only while |Omega_ref| asks for 4 counts in PAD_STUCK_SAMPLES [rad/s] */
#define PAD_STUCK_REF_MIN_RAD_S 0.0251327418f
/** fault reaction: the open-loop vector's deceleration, counts per sample^2 x 2^16 (half of what the limit's torque leaves over the rated load, over the inertia) */
#define PAD_FAULT_STOP_DECEL_Q16 184787L
/** stall: this many samples (300 ms) without a count in the reference's direction while the loop pushes latch PAD_FAULT_STALL */
#define PAD_STALL_SAMPLES 1200L
/** stuck encoder: this many samples (25 ms) without a count latch PAD_FAULT_ENCODER_STUCK */
#define PAD_STUCK_SAMPLES 100L
#if !defined(PAD_FIRMWARE_ENCODER_CPR)
#error "pad_gains.h: define PAD_FIRMWARE_ENCODER_CPR (its encoder's counts per revolution) before including it"
#elif (PAD_FIRMWARE_ENCODER_CPR) != 40000
#error "pad_gains.h: PAD_FIRMWARE_ENCODER_CPR disagrees with the 40000 these gains were verified for; regenerate the header"
#endif
#if !defined(PAD_FIRMWARE_COUNTER_BITS)
#error "pad_gains.h: define PAD_FIRMWARE_COUNTER_BITS (its counter width) before including it"
#elif (PAD_FIRMWARE_COUNTER_BITS) != 32
#error "pad_gains.h: PAD_FIRMWARE_COUNTER_BITS disagrees with the 32 these gains were verified for; regenerate the header"
#endif
#if !defined(PAD_FIRMWARE_DELAY_SAMPLES)
#error "pad_gains.h: define PAD_FIRMWARE_DELAY_SAMPLES (the samples between encoder read and output) before including it"
#elif (PAD_FIRMWARE_DELAY_SAMPLES) != 1
#error "pad_gains.h: PAD_FIRMWARE_DELAY_SAMPLES disagrees with the 1 these gains were verified for; regenerate the header"
#endif
/** alignment: open-loop sweep of 2 electric turns at 10 Hz, at the amplifier limit [samples] */
#define PAD_ALIGN_SWEEP_SAMPLES 800L
/** alignment: the sweep, then the hold at electric angle 0 [samples] */
#define PAD_ALIGN_SAMPLES 1200L
/** alignment: electric angle step of the sweep per sample [rad] */
#define PAD_ALIGN_STEP_RAD 0.0157079641f
/** the same step as a binary angle (2^32 = one turn), for the Q controller */
#define PAD_ALIGN_STEP_TURNS 10737418UL
/** alignment: the rotor is at rest after this many samples (50 ms) without a count; the offset is read then */
#define PAD_ALIGN_REST_SAMPLES 200L
/** alignment: no rest within this many samples (3 s) latches PAD_FAULT_ALIGNMENT */
#define PAD_ALIGN_TIMEOUT_SAMPLES 12000L
/** alignment: the direction test turns the vector a quarter electric turn forward in this many samples */
#define PAD_ALIGN_DIRECTION_SAMPLES 80L
/** alignment: the shaft counts of that quarter turn, CPR/(4k); the counter must move forward by half of it, else PAD_FAULT_DIRECTION */
#define PAD_ALIGN_DIRECTION_COUNTS 56L
/** alignment: the second rest's voltage (0.85 x the limit): the load angle is read from how far the rotor falls back [V] */
#define PAD_ALIGN_LOW_V 42.5f
/** alignment: the limit over that voltage, 1/0.85 (tan e1 = sin d / (this - cos d)) */
#define PAD_ALIGN_INV_RATIO 1.17647064f
/** the same in Q30, for the Q controller */
#define PAD_ALIGN_INV_RATIO_Q30 1263225675L
/** CPR/(2 pi k): shaft counts per electric radian [counts/rad] */
#define PAD_ALIGN_COUNTS_PER_ELECTRIC_RAD 35.7651558f
/** alignment: the direction test's electric angle step per sample [rad] */
#define PAD_ALIGN_DIRECTION_STEP_RAD 0.0196349546f
/** the same step as a binary angle (2^32 = one turn), for the Q controller */
#define PAD_ALIGN_DIRECTION_STEP_TURNS 13421773UL
/** 2*pi/(CPR*Ts): Omega_meas = (int32 count difference) * this [rad/s per count] */
#define PAD_SPEED_SCALE_RAD_S_PER_COUNT 0.628318548f
/** 2*pi/CPR: alpha = (((counts mod CPR)*k) mod CPR) * this, integer first (CPR/k is not an integer) [rad per count] */
#define PAD_ANGLE_SCALE_RAD_PER_COUNT 0.00015707963f
/** dq -> xy output updates per period the gains were verified with (the reference controller writes once per period: 1) */
#define PAD_OUTPUT_UPDATES 1L
/** computation delay between encoder read and output, samples */
#define PAD_DELAY_SAMPLES 1L
/** 1: output angle advanced by Omega_meas*k*(delay + 1/2)*Ts */
#define PAD_ANGLE_COMPENSATION 1
/** k*(delay + 1/2)*Ts, or 0 without compensation: advance = Omega_meas * this [s] */
#define PAD_ANGLE_ADVANCE_S 0.0667499974f
/** the angle advance is clamped to +-this (float32 pi) [rad] */
#define PAD_ANGLE_ADVANCE_LIMIT_RAD 3.14159274f
/** k*pi/CPR: half a count of electric angle, added after the advance: the count floor(theta*CPR/2pi) reads theta half a count low on average [rad] */
#define PAD_ANGLE_OFFSET_RAD 0.0139800869f

/* ---- integrity of the numbers (independent of the file's bytes) -------- */

/** the float loop constants in this order, as a float initialiser */
#define PAD_GAINS_F32_CONSTANTS { PAD_KI_TS_V_S_PER_RAD, PAD_KP_V_S_PER_RAD, PAD_VD_V, PAD_VQ_LIMIT_V, PAD_V_LIMIT_V, PAD_SPEED_SCALE_RAD_S_PER_COUNT, PAD_ANGLE_SCALE_RAD_PER_COUNT, PAD_ANGLE_ADVANCE_S, PAD_ANGLE_OFFSET_RAD, PAD_FAULT_HOLD_V, PAD_OMEGA_REF_MAX_RAD_S, PAD_STUCK_VQ_V, PAD_STUCK_REF_MIN_RAD_S }
/** CRC-32 (IEEE 802.3, as zlib) of PAD_GAINS_F32_CONSTANTS as little-endian IEEE-754 float32 bytes: check it on the target against what is in flash */
#define PAD_GAINS_F32_CONSTANTS_CRC32 0x807F3B93UL

#endif /* PAD_GAINS_H */
