% The bench cases lab1d, arenstorf and flight3d of crates/quadsim/examples/bench_cases.rs with
% Octave's ode45 (issue 5, item 3). Run from the repository root:
%
%     octave-cli --no-gui bench/compare_octave.m     % or: REPEAT=20 REPEAT_3D=5 octave-cli ...
%
% lab1d: z'' = 0.2*g from rest on [0, 5] s, ode45's defaults (RelTol 1e-3, AbsTol 1e-6);
% arenstorf: one period of the Arenstorf orbit at RelTol = AbsTol = 1e-9;
% flight3d_ode: quadsim's flight3d written out in Octave: the 10 s closed-loop Crazyflie flight
% (17 states with motor lag, SE(3) geometric controller evaluated inside the right-hand side,
% circle of radius 1 m about (0, 0, 1) m in 4 s, from rest at (1, 0, 1) m with the motors at
% hover speed) at RelTol 1e-6, AbsTol 1e-8; its row adds final_tracking_error_m, the distance of
% the final position from the reference at t = 10 s. All are called as [t, y] = ode45(...)
% (output rows only; Octave 7.3 sets Refine 4 as MATLAB does but does not apply it, so there is
% one row per step: flight3d_ode returns 670 rows for 669 steps). The wall time is the median of
% REPEAT (flight3d_ode: REPEAT_3D, default 3) tic/toc timings after one warm-up run; the
% evaluation and step counts come from an untimed run with odeset('Stats', 'on'). One JSON line
% per case on stdout.

1;

function [nfev, nsteps] = ode_stats(f, tspan, y0, opts)
  txt = evalc('[tt, yy] = ode45(f, tspan, y0, odeset(opts, ''Stats'', ''on''));');
  nfev = str2double(regexp(txt, 'function calls:\s*(\d+)', 'tokens', 'once'){1});
  nsteps = str2double(regexp(txt, 'successful steps:\s*(\d+)', 'tokens', 'once'){1});
end

function [wall, yend] = ode_time(f, tspan, y0, opts, repeat)
  [t, y] = ode45(f, tspan, y0, opts);  % warm-up
  walls = zeros(repeat, 1);
  for k = 1:repeat
    tic;
    [t, y] = ode45(f, tspan, y0, opts);
    walls(k) = toc;
  end
  wall = median(walls);
  yend = y(end, :);
end

function dy = arenstorf_rhs(t, y)
  mu = 0.012277471;
  mu2 = 1 - mu;
  d1 = ((y(1) + mu)^2 + y(2)^2)^1.5;
  d2 = ((y(1) - mu2)^2 + y(2)^2)^1.5;
  dy = [y(3); y(4);
        y(1) + 2*y(4) - mu2*(y(1) + mu)/d1 - mu*(y(1) - mu2)/d2;
        y(2) - 2*y(3) - mu2*y(2)/d1 - mu*y(2)/d2];
end

function print_row(name, wall, nfev, err, nsteps, extra)
  if nargin < 6
    extra = '';
  end
  printf('{"tool":"octave","case":"%s","median_s":%.9e,"evals":%d,"end_error":%.9e,"steps":%d%s}\n', ...
         name, wall, nfev, err, nsteps, extra);
end

% flight3d_ode: the port of quadsim's Quad3d::deriv (model/quad3d.rs: Layout::X, SPIN, motor
% lag, quaternion norm penalty, rotation from the normalised quaternion, no drag, ground off)
% closed by Geometric::command (control/geometric.rs, default gains) tracking
% Reference::Circle (mission.rs), for Vehicle::crazyflie() (model/params.rs) and G = 9.81.
function P = flight3d_params()
  P.g = 9.81;
  P.m = 0.030;
  P.I = [1.43e-5; 1.43e-5; 2.89e-5];
  P.kF = 2.3e-8;
  P.kM = 7.8e-10;
  P.tau = 0.072;
  P.wmin = 0;
  P.wmax = 2500;
  a = 0.043*sqrt(0.5);                 % Layout::X: r1 = (a, a), r2 = (a, -a), ...
  P.rx = [a; a; -a; -a];
  P.ry = [a; -a; -a; a];
  P.spin = [1; -1; 1; -1];
  % Mixer::from_rotors: [T; tau_x; tau_y; tau_z] = M*F, inverted once.
  P.mixinv = inv([1 1 1 1; P.ry'; -P.rx'; P.spin'*(P.kM/P.kF)]);
  P.kp = [6.5; 6.5; 15];
  P.kd = [4; 4; 9];
  P.kR = 310;
  P.kw = 57;
  P.center = [0; 0; 1];
  P.radius = 1;
  P.om = 2*pi/4;                       % period 4 s
end

function ref = flight3d_ref(P, t)
  % Reference::Circle::at (the formula runs on past the duration; yaw = yaw rate = 0).
  s = sin(P.om*t);
  c = cos(P.om*t);
  ref.pos = P.center + P.radius*[c; s; 0];
  ref.vel = [-P.radius*P.om*s; P.radius*P.om*c; 0];
  ref.acc = [-P.radius*P.om^2*c; -P.radius*P.om^2*s; 0];
end

function dx = flight3d_rhs(t, x)
  persistent P
  if isempty(P)
    P = flight3d_params();
  end
  % Rotation body -> world of the normalised quaternion (nalgebra's to_rotation_matrix).
  qn = x(7:10) / sqrt(x(8)^2 + x(9)^2 + x(10)^2 + x(7)^2);
  w = qn(1); i = qn(2); j = qn(3); k = qn(4);
  R = [w*w + i*i - j*j - k*k, 2*i*j - 2*w*k,         2*w*j + 2*i*k;
       2*w*k + 2*i*j,         w*w - i*i + j*j - k*k, 2*j*k - 2*w*i;
       2*i*k - 2*w*j,         2*w*i + 2*j*k,         w*w - i*i - j*j + k*k];
  % Geometric::command (cross products written out: Octave's cross() is slow).
  ref = flight3d_ref(P, t);
  fdes = P.m*(-P.kp.*(x(1:3) - ref.pos) - P.kd.*(x(4:6) - ref.vel) + ref.acc);
  fdes(3) += P.m*P.g;
  thrust = fdes'*R(:, 3);
  n = norm(fdes);
  if n > 1e-12
    b3 = fdes/n;
  else
    b3 = R(:, 3);
  end
  b2 = [0; b3(3); -b3(2)];             % b3 x c1 with c1 = (cos yaw, sin yaw, 0) = (1, 0, 0)
  if norm(b2) > 1e-12
    b2 = b2/norm(b2);
  else
    b2 = R(:, 2);
  end
  b1 = [b2(2)*b3(3) - b2(3)*b3(2); b2(3)*b3(1) - b2(1)*b3(3); b2(1)*b3(2) - b2(2)*b3(1)];
  Rd = [b1, b2, b3];
  S = 0.5*(Rd'*R - R'*Rd);
  eR = [-S(2, 3); S(1, 3); -S(1, 2)];
  om = x(11:13);                       % e_omega = om - (0, 0, yaw rate) = om
  Iw = P.I.*om;
  u2 = P.I.*(-P.kR*eR - P.kw*om) + [om(2)*Iw(3) - om(3)*Iw(2); om(3)*Iw(1) - om(1)*Iw(3);
                                      om(1)*Iw(2) - om(2)*Iw(1)];
  F = max(P.mixinv*[thrust; u2], 0);
  cmd = min(max(sqrt(F/P.kF), P.wmin), P.wmax);
  % Quad3d::deriv with motor lag (the command is already within [wmin, wmax]).
  wm = x(14:17);
  f = P.kF*wm.^2;
  T = sum(f);
  tau = [P.ry'*f; -P.rx'*f; P.kM*(P.spin'*wm.^2)];
  q = x(7:10);
  err = q'*q - 1;
  p = om(1); qq = om(2); r = om(3);
  dq = 0.5*[-q(2)*p - q(3)*qq - q(4)*r;
             q(1)*p + q(3)*r - q(4)*qq;
             q(1)*qq - q(2)*r + q(4)*p;
             q(1)*r + q(2)*qq - q(3)*p] - err*q;
  dw = [(tau(1) - (P.I(3) - P.I(2))*qq*r)/P.I(1);
        (tau(2) - (P.I(1) - P.I(3))*p*r)/P.I(2);
        (tau(3) - (P.I(2) - P.I(1))*p*qq)/P.I(3)];
  dx = [x(4:6); R(:, 3)*T/P.m - [0; 0; P.g]; dq; dw; (cmd - wm)/P.tau];
end

repeat = str2double(getenv('REPEAT'));
if isnan(repeat) || repeat < 1
  repeat = 10;
end
repeat3d = str2double(getenv('REPEAT_3D'));
if isnan(repeat3d) || repeat3d < 1
  repeat3d = 3;
end
g = 9.81;

% lab1d
a = 0.2*g;
f = @(t, x) [x(2); a];
opts = odeset('RelTol', 1e-3, 'AbsTol', 1e-6);
[wall, yend] = ode_time(f, [0 5], [0; 0], opts, repeat);
[nfev, nsteps] = ode_stats(f, [0 5], [0; 0], opts);
err = max(abs(yend - [0.5*a*25, a*5]));
print_row('lab1d', wall, nfev, err, nsteps);

% arenstorf
T = 17.0652165601579625588917206249;
y0 = [0.994; 0; 0; -2.00158510637908252240537862224];
opts = odeset('RelTol', 1e-9, 'AbsTol', 1e-9);
[wall, yend] = ode_time(@arenstorf_rhs, [0 T], y0, opts, repeat);
[nfev, nsteps] = ode_stats(@arenstorf_rhs, [0 T], y0, opts);
err = max(abs(yend(:) - y0));
print_row('arenstorf', wall, nfev, err, nsteps);

% flight3d_ode
P = flight3d_params();
hover = sqrt(P.m*P.g/4/P.kF);          % Vehicle::hover_speed: sqrt((m g/4)/kF)
x0 = [1; 0; 1; zeros(3, 1); 1; zeros(6, 1); hover*ones(4, 1)];
opts = odeset('RelTol', 1e-6, 'AbsTol', 1e-8);
[wall, yend] = ode_time(@flight3d_rhs, [0 10], x0, opts, repeat3d);
[nfev, nsteps] = ode_stats(@flight3d_rhs, [0 10], x0, opts);
ref = flight3d_ref(P, 10);
track = norm(yend(1:3)' - ref.pos);
print_row('flight3d_ode', wall, nfev, NaN, nsteps, sprintf(',"final_tracking_error_m":%.15e', track));
