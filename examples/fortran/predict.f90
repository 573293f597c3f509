! A Fortran host program: the same prediction as examples/c/predict.c through the gtab module.
! Build: gfortran -I build include/gtab.f90 examples/fortran/predict.f90 target/release/libgtab.a -lpthread -ldl -lm
program predict
  use, intrinsic :: iso_c_binding
  use gtab
  implicit none
  type(gtab_case) :: c, bad, cells(3)
  type(gtab_coefficients) :: coef
  type(gtab_prediction) :: p, out(3)
  type(gtab_parcel) :: parcel
  type(gtab_parcel_step) :: st
  integer(c_int32_t) :: s, status(3)
  integer :: i
  character(len=1024) :: fit_file

  c%particle_diameter = 20d-6
  c%particle_density = 2650d0
  c%hamaker = 8d-19
  c%restitution = 0.9d0
  c%aggregate_diameter = 400d-6
  c%solid_fraction = 0.6d0
  c%particles = 5484d0
  c%fluid_density = 1.2d0
  c%kinematic_viscosity = 1.5d-5
  c%turbulence_kind = GTAB_TURBULENCE_RE_LAMBDA_ETA
  c%turbulence_a = 64d0
  c%turbulence_b = 20d-6 / 0.8d0

  s = gtab_coefficients_default(coef)
  s = gtab_predict(c, coef, p)
  if (s /= GTAB_OK) then
     print '(a)', 'gtab_predict failed: '//gtab_last_error()
     stop 1
  end if
  print '(a,a)', 'gtab ', gtab_version_string()
  print '(a,i0)', 'regime ', p%regime
  print '(a,es25.17)', 't_br ', p%t_br
  print '(a,es25.17)', 'ad_eta ', p%ad_eta

  s = gtab_parcel_init(c, parcel)
  do i = 1, 100
     if (parcel%broken /= 0) exit
     s = gtab_parcel_advance(parcel, c, coef, p%t_br / 7d0, st)
  end do
  print '(a,es25.17)', 'parcel_breakup_age ', parcel%breakup_age

  bad = c
  bad%particle_diameter = -1d0
  s = gtab_predict(bad, coef, p)
  print '(a,i0,a,a)', 'bad_input ', s, ' ', gtab_last_error()

  cells = c
  cells(2)%turbulence_a = 43d0
  cells(3)%hamaker = 1d-21
  s = gtab_predict_batch(cells, 3_c_size_t, coef, out, status)
  print '(a,3(1x,i0))', 'batch_regimes', out%regime

  ! A fitted coefficient file, if one is named on the command line (as `gtab calibrate` writes it).
  if (command_argument_count() >= 1) then
     call get_command_argument(1, fit_file)
     s = gtab_coefficients_load(fit_file, coef)
     if (s /= GTAB_OK) then
        print '(a)', 'gtab_coefficients_load failed: '//gtab_last_error()
        stop 1
     end if
     print '(a,es25.17)', 'loaded_c_k ', coef%c_k
     s = gtab_coefficients_load(trim(fit_file)//'.missing', coef)
     print '(a,i0,a,a)', 'load_missing ', s, ' ', gtab_last_error()
  end if
end program predict
