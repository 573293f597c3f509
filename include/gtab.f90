!> Fortran bindings of the gtab C library (include/gtab.h) through iso_c_binding.
!> SI units throughout; every function returns an int32 status (GTAB_OK = 0).
module gtab
  use, intrinsic :: iso_c_binding
  implicit none
  private

  integer(c_int32_t), parameter, public :: GTAB_OK = 0, GTAB_ERR_NULL = 1, GTAB_ERR_INVALID = 2, &
       GTAB_ERR_TURBULENCE_KIND = 3, GTAB_ERR_INTERNAL = 4, GTAB_ERR_BUFFER = 5
  integer(c_int32_t), parameter, public :: GTAB_REGIME_INSTANTANEOUS = 0, GTAB_REGIME_DELAYED = 1, &
       GTAB_REGIME_NONE = 2
  integer(c_int32_t), parameter, public :: GTAB_TURBULENCE_URMS_ETA = 0, GTAB_TURBULENCE_K_EPSILON = 1, &
       GTAB_TURBULENCE_RE_LAMBDA_ETA = 2

  !> One case (see GtabCase in gtab.h): zero means "default" for restitution, youngs_modulus,
  !> solid_fraction, max_solid_fraction and particles.
  type, bind(C), public :: gtab_case
     real(c_double) :: particle_diameter = 0, particle_density = 0, hamaker = 0, restitution = 0, &
          youngs_modulus = 0, aggregate_diameter = 0, solid_fraction = 0, max_solid_fraction = 0, &
          particles = 0, fluid_density = 0, kinematic_viscosity = 0
     integer(c_int32_t) :: turbulence_kind = 0
     real(c_double) :: turbulence_a = 0, turbulence_b = 0
  end type gtab_case

  type, bind(C), public :: gtab_coefficients
     real(c_double) :: c_f, c_k, c_d, c_b, c_theta, rate_constant, ad_eta_crit, ad_eta_instant
  end type gtab_coefficients

  type, bind(C), public :: gtab_prediction
     integer(c_int32_t) :: regime, criterion_agrees
     real(c_double) :: t_br, t_br_over_tau_f, breakup_rate, full_fragmentation_time, ad, ad_eta, re_d, &
          re_lambda, bond, granular_temperature, solids_viscosity, tau_p, tau_f, ad_c, omega_sq, damping_time
  end type gtab_prediction

  type, bind(C), public :: gtab_parcel
     real(c_double) :: y, dydt, age, n_c, breakup_age
     integer(c_int32_t) :: broken
  end type gtab_parcel

  type, bind(C), public :: gtab_parcel_step
     integer(c_int32_t) :: regime, broke_in_step
     real(c_double) :: breakup_time_in_step, released, breakup_rate
  end type gtab_parcel_step

  public :: gtab_coefficients_default, gtab_coefficients_load, gtab_predict, gtab_predict_batch, &
       gtab_parcel_init, gtab_parcel_advance, gtab_last_error, gtab_version_string, gtab_set_threads, &
       gtab_threads

  interface
     function gtab_coefficients_default(out) bind(C, name="gtab_coefficients_default") result(s)
       import :: c_int32_t, gtab_coefficients
       type(gtab_coefficients), intent(out) :: out
       integer(c_int32_t) :: s
     end function
     function gtab_predict(case, coefficients, out) bind(C, name="gtab_predict") result(s)
       import :: c_int32_t, gtab_case, gtab_coefficients, gtab_prediction
       type(gtab_case), intent(in) :: case
       type(gtab_coefficients), intent(in) :: coefficients
       type(gtab_prediction), intent(out) :: out
       integer(c_int32_t) :: s
     end function
     function gtab_predict_batch(cases, n, coefficients, out, status) bind(C, name="gtab_predict_batch") result(s)
       import :: c_int32_t, c_size_t, gtab_case, gtab_coefficients, gtab_prediction
       integer(c_size_t), value :: n
       type(gtab_case), intent(in) :: cases(n)
       type(gtab_coefficients), intent(in) :: coefficients
       type(gtab_prediction), intent(out) :: out(n)
       integer(c_int32_t), intent(out) :: status(n)
       integer(c_int32_t) :: s
     end function
     ! Threads of gtab_predict_batch: 0 default, 1 serial (e.g. one MPI rank per core), n a pool.
     function gtab_set_threads(n) bind(C, name="gtab_set_threads") result(s)
       import :: c_int32_t
       integer(c_int32_t), value :: n
       integer(c_int32_t) :: s
     end function
     function gtab_threads() bind(C, name="gtab_threads") result(n)
       import :: c_int32_t
       integer(c_int32_t) :: n
     end function
     function gtab_parcel_init(case, parcel) bind(C, name="gtab_parcel_init") result(s)
       import :: c_int32_t, gtab_case, gtab_parcel
       type(gtab_case), intent(in) :: case
       type(gtab_parcel), intent(out) :: parcel
       integer(c_int32_t) :: s
     end function
     function gtab_parcel_advance(parcel, case, coefficients, dt, step) bind(C, name="gtab_parcel_advance") result(s)
       import :: c_int32_t, c_double, gtab_case, gtab_coefficients, gtab_parcel, gtab_parcel_step
       type(gtab_parcel), intent(inout) :: parcel
       type(gtab_case), intent(in) :: case
       type(gtab_coefficients), intent(in) :: coefficients
       real(c_double), value :: dt
       type(gtab_parcel_step), intent(out) :: step
       integer(c_int32_t) :: s
     end function
     function c_gtab_coefficients_load(path, out) bind(C, name="gtab_coefficients_load") result(s)
       import :: c_int32_t, c_char, gtab_coefficients
       character(kind=c_char), intent(in) :: path(*)
       type(gtab_coefficients), intent(out) :: out
       integer(c_int32_t) :: s
     end function
     function c_gtab_last_error(buf, len) bind(C, name="gtab_last_error") result(s)
       import :: c_int32_t, c_char, c_size_t
       character(kind=c_char), intent(out) :: buf(*)
       integer(c_size_t), value :: len
       integer(c_int32_t) :: s
     end function
     function c_gtab_version() bind(C, name="gtab_version") result(p)
       import :: c_ptr
       type(c_ptr) :: p
     end function
  end interface

contains

  !> Reads a coefficient file (TOML: a `gtab calibrate` FIT.toml, or `preset = "paper"` with any
  !> coefficients beside it) into `out`; GTAB_ERR_INVALID with the reason in gtab_last_error().
  function gtab_coefficients_load(path, out) result(s)
    character(len=*), intent(in) :: path
    type(gtab_coefficients), intent(out) :: out
    integer(c_int32_t) :: s
    s = c_gtab_coefficients_load(trim(path)//c_null_char, out)
  end function

  !> The last error message of this thread as a Fortran string.
  function gtab_last_error() result(msg)
    character(len=:), allocatable :: msg
    character(kind=c_char) :: buf(512)
    integer(c_int32_t) :: s
    integer :: i
    s = c_gtab_last_error(buf, int(size(buf), c_size_t))
    i = 0
    do while (i < size(buf))
       if (buf(i + 1) == c_null_char) exit
       i = i + 1
    end do
    allocate(character(len=i) :: msg)
    msg = transfer(buf(1:i), msg)
  end function

  !> The library version.
  function gtab_version_string() result(v)
    character(len=:), allocatable :: v
    character(kind=c_char), pointer :: chars(:)
    integer :: n
    call c_f_pointer(c_gtab_version(), chars, [32])
    n = 0
    do while (chars(n + 1) /= c_null_char .and. n < 32)
       n = n + 1
    end do
    allocate(character(len=n) :: v)
    v = transfer(chars(1:n), v)
  end function
end module gtab
