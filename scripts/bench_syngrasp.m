function bench_syngrasp(scenario_file, expected_file, seconds, max_reps, check_label)
% bench_syngrasp(SCENARIO_FILE, EXPECTED_FILE, SECONDS, MAX_REPS, CHECK_LABEL)
%
% graspkit's own Octave code (not SynGrasp's): times SynGrasp 2.2's per-update
% work on one reference case of tests/data/syngrasp/, after checking that what
% it computes equals the case's expected.json. EXPECTED_FILE may instead be
% `graspkit analyze`'s output for the scenario (same keys; for a scenario with
% no expected.json): CHECK_LABEL names what it is in the output (default: the
% file's name). Run by scripts/bench_syngrasp.sh,
% which puts SynGrasp 2.2 (and the run-time fixes of its defects, see below) on
% the path; SynGrasp itself is never part of this repository.
%
% The case is built with SynGrasp's own functions:
%   hand         SGparadigmatic / SGhuman24DoF / SGDLRHandII / SG3Fingered /
%                SGmodularHand / SGunderActuated1
%   synergies    SGsantelloSynergies + SGdefineSynergies (first N columns), or
%                SGdefineSynergies with the scenario's matrix
%   q            the scenario's q, or SynGrasp's Santello mean posture qm
%   contacts     SGaddContact(hand, type, finger+1, link+1, alpha) (the scenario
%                is 0-based, SynGrasp 1-based; alpha scales the link's DH a)
%   object       SGmakeObject(hand, center), or SGmakeObject(hand): the centroid
%                of the contact points; normals point to the centre
%   stiffness    SGjointStiffness (Kq = k I), SGsynergyStiffness (Kz = k I),
%                SGcontactStiffness (Kc = k I); 1 when absent
%
% One update, the work `graspkit bench` times (src/analysis/mod.rs, Stage and
% run_stage; src/report/bench.rs), stage by stage, in graspkit's order:
%   kinematics              SGmoveHand(hand without contacts, q): SGmakeFinger
%                           per finger, SGfingertips, SGjoints
%   contacts_h_g_j          SGaddContact for each contact (as SGmoveHand does
%                           for a hand with contacts; SynGrasp recomputes the
%                           whole Jtilde, SGjacobianMatrix, at every contact
%                           added), then SGmakeObject: normals, H
%                           (SGselectionMatrix), G (SGgraspMatrix), Jtilde
%                           (SGjacobianMatrix), J = H Jtilde, JS = J S.
%                           For a hand with a reflected finger base
%                           (three_fingered) J's columns of that finger's joints
%                           change sign (the reference's correction of SynGrasp's
%                           Jacobian; a few microseconds)
%   metrics                 SGminSVG(G), SGgraspIsotropyIndex(G),
%                           SGdistSingularConfiguration(G,J),
%                           SGmanipEllipsoidVolume(G,J), SGunifTransf(G,J)
%   stiffness               SGcontactStiffness (Kc; SGmakeObject reset it to I)
%                           and K = SGgraspStiffness(hand, object)
%   quasistatic_maps_and_e  SGquasistaticMaps: V, P, Q, T, Y (and Vq, Pq, X);
%                           E = ima(P), SynGrasp's basis of the controllable
%                           internal forces (as its examples/Basic/example.m);
%                           the rigid-body motions as SGrbMotions computes them,
%                           Zrb = ker(P), Urb = V Zrb, Qrb = Q Zrb, on the maps
%                           already made (SGrbMotions itself would call
%                           SGquasistaticMaps a second time: not charged here)
% Each repetition moves the hand to q + 1e-4 ((it mod 7) - 3), as graspkit bench
% perturbs q, and times every stage with tic/toc; the medians are printed.
%
% The checks, at the scenario's q (the same update function as the timed one):
% q, fingertips, contact points and normals, object centre, H, G, J, S, JS, V,
% P, Q, T, Y, K, the five metrics (where expected.json marks the configuration
% singular, a list or a tiny value in one of the three metrics of HO = pinv(G)' J,
% those three are noise and not compared), the delta_* of SGquasistatic for the
% scenario's delta_zr, and the subspaces R(P) (E) and N(P) (Zrb, Urb, Qrb) with
% their dimensions, against expected.json: each within 1e-6 relative to the
% largest entry of the reference (at least 1); subspaces by their orthogonal
% projectors. force_check and kin_manipulability_eigenvalues are not part of
% the update and are not checked. Against `graspkit analyze`'s output the
% checks and the singular-configuration rule are the same, applied to
% graspkit's values.
%
% Last line printed, for the driver:
%   SGBENCH case=.. nq=.. nz=.. nc=.. nl=.. reps=.. total_ms=.. <stage>_ms=..
%           checks=pass|FAIL passed=N/M

  if nargin < 3 || isempty(seconds), seconds = 1.5; end
  if nargin < 4 || isempty(max_reps), max_reps = 5000; end
  if nargin < 5 || isempty(check_label), check_label = file_name(expected_file); end
  warning('off', 'all');

  sc = jsondecode(fileread(scenario_file));
  ex_text = fileread(expected_file);
  ex = jsondecode(ex_text);
  ctx = build_case(sc);
  fprintf('case %s: hand %s (%s), nq = %d, nz = %d, contacts = %d, nl = %d\n', ...
          sc.name, sc.hand, ctx.hand_fn, ctx.nq, ctx.nz, ctx.nc, ctx.nl);
  if any(ctx.refl_cols)
    fprintf('  reflected finger bases: J columns of joints %s change sign\n', ...
            mat2str(find(ctx.refl_cols(:)')));
  end

  % ---- checks, at the scenario's q ----
  [hand, object, out] = sg_update(ctx, ctx.q);
  [npass, ntot, failed] = check_case(ctx, sc, ex, ex_text, hand, object, out);
  if isempty(failed)
    fprintf('  checks against %s: all %d passed\n', check_label, ntot);
  else
    fprintf('  checks against %s: %d of %d passed; FAILED: %s\n', ...
            check_label, npass, ntot, strjoin(failed, ', '));
  end

  % ---- timing ----
  stages = {'kinematics', 'contacts_h_g_j', 'metrics', 'stiffness', ...
            'quasistatic_maps_and_e'};
  for it = 0:2  % warm-up
    sg_update(ctx, ctx.q + 1e-4 * (mod(it, 7) - 3));
  end
  t0 = tic;
  sg_update(ctx, ctx.q);
  est = toc(t0);
  reps = max(5, min(max_reps, ceil(seconds / max(est, 1e-6))));
  tt = zeros(reps, numel(stages) + 1);
  tot = zeros(reps, 1);
  for it = 0:reps - 1
    qi = ctx.q + 1e-4 * (mod(it, 7) - 3);
    t1 = tic;
    [~, ~, o] = sg_update(ctx, qi);
    tot(it + 1) = toc(t1);
    tt(it + 1, :) = o.t;
  end
  med = median(tt, 1) * 1e3;
  medtot = median(tot) * 1e3;
  fprintf('  SynGrasp: %d updates, median %.3f ms per update\n', reps, medtot);
  for s = 1:numel(stages)
    fprintf('    %-24s %9.3f ms\n', stages{s}, med(s));
    if s == 2
      fprintf('      of which SGaddContact %7.3f ms (%d calls, each recomputing Jtilde)\n', med(6), ctx.nc);
    end
  end
  line = sprintf('SGBENCH case=%s nq=%d nz=%d nc=%d nl=%d reps=%d total_ms=%.6f', ...
                 sc.name, ctx.nq, ctx.nz, ctx.nc, ctx.nl, reps, medtot);
  for s = 1:numel(stages)
    line = [line, sprintf(' %s_ms=%.6f', stages{s}, med(s))];
  end
  line = [line, sprintf(' addcontact_ms=%.6f', med(6))];
  if isempty(failed), st = 'pass'; else, st = 'FAIL'; end
  fprintf('%s checks=%s passed=%d/%d\n', line, st, npass, ntot);
end

% -------------------------------------------------------------------------
function ctx = build_case(sc)
  switch sc.hand
    case 'paradigmatic',   ctx.hand_fn = 'SGparadigmatic';
    case 'human24',        ctx.hand_fn = 'SGhuman24DoF';
    case 'dlr_ii',         ctx.hand_fn = 'SGDLRHandII';
    case 'three_fingered', ctx.hand_fn = 'SG3Fingered';
    case 'modular',        ctx.hand_fn = 'SGmodularHand';
    case 'underactuated1', ctx.hand_fn = 'SGunderActuated1';
    otherwise, error('bench_syngrasp: unknown hand %s', sc.hand);
  end
  hand = feval(ctx.hand_fn);
  nq = numel(hand.q);

  qm = [];
  if isfield(sc, 'synergies') && ~isempty(sc.synergies)
    if isfield(sc.synergies, 'santello')
      [qm, S] = SGsantelloSynergies;
      hand = SGdefineSynergies(hand, S(:, 1:sc.synergies.santello), qm);
    else
      hand = SGdefineSynergies(hand, sc.synergies.matrix, hand.q);
    end
  end
  if ischar(sc.q)
    if ~strcmp(sc.q, 'santello_mean'), error('bench_syngrasp: q = %s', sc.q); end
    if isempty(qm), [qm, ~] = SGsantelloSynergies; end
    ctx.q = qm(:);
  else
    ctx.q = sc.q(:);
  end
  if numel(ctx.q) ~= nq, error('bench_syngrasp: q has %d values, the hand %d joints', numel(ctx.q), nq); end

  k = stiffness_of(sc, 'joint');
  hand = SGjointStiffness(hand, k);
  hand = SGsynergyStiffness(hand, stiffness_of(sc, 'synergy'));
  ctx.kc = stiffness_of(sc, 'contact');

  c = sc.contacts;
  if ~iscell(c), c = num2cell(c); end
  ctx.nc = numel(c);
  types = {'hard_finger', 'soft_finger', 'complete'};
  for i = 1:ctx.nc
    ctx.ctype(i) = find(strcmp(types, c{i}.type));
    ctx.cfinger(i) = c{i}.finger + 1;
    ctx.clink(i) = c{i}.link + 1;
    ctx.calpha(i) = c{i}.alpha;
  end
  if any(ctx.ctype ~= 1)
    error('bench_syngrasp: %s has soft_finger or complete contacts: SynGrasp''s quasi-static functions assume 3 force components per contact (skipped)', sc.name);
  end
  ctx.has_center = isfield(sc, 'object') && isfield(sc.object, 'center');
  if ctx.has_center, ctx.center = sc.object.center(:); end

  % Fingers whose base is a reflection: SynGrasp's J has the wrong sign there.
  refl = zeros(1, hand.n);
  for f = 1:hand.n
    refl(f) = det(hand.F{f}.base(1:3, 1:3)) < 0;
  end
  ctx.refl_cols = logical(refl(hand.qin));

  hand.cp = [];
  ctx.hand0 = hand;
  ctx.nq = nq;
  ctx.nz = size(hand.S, 2);
  ctx.nl = 3 * ctx.nc;
end

function k = stiffness_of(sc, name)
  k = 1;
  if isfield(sc, 'stiffness') && isfield(sc.stiffness, name)
    k = sc.stiffness.(name);
  end
end

% -------------------------------------------------------------------------
% One update at q: the timed work. out.t holds the five stages' seconds.
function [hand, object, out] = sg_update(ctx, q)
  out.t = zeros(1, 6);
  % kinematics
  t = tic;
  hand = SGmoveHand(ctx.hand0, q);
  out.t(1) = toc(t);
  % contacts_h_g_j
  t = tic;
  for i = 1:ctx.nc
    hand = SGaddContact(hand, ctx.ctype(i), ctx.cfinger(i), ctx.clink(i), ctx.calpha(i));
  end
  out.t(6) = toc(t);  % of which the SGaddContact calls (each computes Jtilde)
  if ctx.has_center
    [hand, object] = SGmakeObject(hand, ctx.center);
  else
    [hand, object] = SGmakeObject(hand);
  end
  if any(ctx.refl_cols)
    hand.J(:, ctx.refl_cols) = -hand.J(:, ctx.refl_cols);
    hand.JS = hand.J * hand.S;
  end
  out.t(2) = toc(t);
  % metrics
  t = tic;
  G = object.G;
  J = hand.J;
  out.quality.min_singular_value_G = SGminSVG(G);
  out.quality.isotropy_index = SGgraspIsotropyIndex(G);
  out.quality.dist_singular_configuration = SGdistSingularConfiguration(G, J);
  out.quality.manipulability_ellipsoid_volume = SGmanipEllipsoidVolume(G, J);
  out.quality.uniformity_of_transformation = SGunifTransf(G, J);
  out.t(3) = toc(t);
  % stiffness
  t = tic;
  object = SGcontactStiffness(object, ctx.kc);
  out.K = SGgraspStiffness(hand, object);
  out.t(4) = toc(t);
  % quasistatic_maps_and_e
  t = tic;
  out.maps = SGquasistaticMaps(hand, object);
  out.E = ima(out.maps.P);
  out.Zrb = ker(out.maps.P);
  out.Urb = out.maps.V * out.Zrb;
  out.Qrb = out.maps.Q * out.Zrb;
  out.t(5) = toc(t);
end

% -------------------------------------------------------------------------
function [npass, ntot, failed] = check_case(ctx, sc, ex, ex_text, hand, object, out)
  npass = 0; ntot = 0; failed = {};
  m = out.maps;
  got = struct( ...
    'q', hand.q(:), ...
    'fingertips', hand.ftips', ...
    'contact_points', hand.cp(1:3, :)', ...
    'contact_normals', object.normals', ...
    'object_center', object.center(:), ...
    'H', hand.H, 'G', object.G, 'J', hand.J, 'S', hand.S, 'JS', hand.JS, ...
    'V', m.V, 'P', m.P, 'Q', m.Q, 'T', m.T, 'Y', m.Y, 'K', out.K);
  if isfield(sc, 'delta_zr')
    var = SGquasistatic(hand, object, sc.delta_zr(:));
    f = fieldnames(var);
    for i = 1:numel(f), got.(f{i}) = var.(f{i}); end
  end
  keys = fieldnames(got);
  for i = 1:numel(keys)
    key = keys{i};
    if ~isfield(ex, key), continue; end
    [ok, err] = close_enough(got.(key), ex.(key));
    [npass, ntot, failed] = tally(npass, ntot, failed, key, ok, err);
  end
  % The three metrics of HO = pinv(G)' J (SGdistSingularConfiguration,
  % SGmanipEllipsoidVolume, SGunifTransf) are numerical noise where HO HO' is
  % singular; expected.json marks such a configuration with a list ([0]) or a
  % tiny value (|v| < 1e-5) for one of them: then none of the three is compared.
  ho = {'dist_singular_configuration', 'manipulability_ellipsoid_volume', ...
        'uniformity_of_transformation'};
  singular = false;
  for i = 1:numel(ho)
    if ~isfield(ex.quality, ho{i}) || is_list(ex_text, ho{i}) ...
       || abs(ex.quality.(ho{i})) < 1e-5
      singular = true;
    end
  end
  if singular
    fprintf('  singular configuration (expected.json): %s not compared\n', strjoin(ho, ', '));
  end
  qn = fieldnames(out.quality);
  for i = 1:numel(qn)
    key = qn{i};
    if ~isfield(ex.quality, key) || (singular && any(strcmp(ho, key))), continue; end
    r = ex.quality.(key);
    if is_list(ex_text, key) || ~isnumeric(r) || ~isscalar(r), continue; end
    [ok, err] = close_enough(real(out.quality.(key)), r);
    [npass, ntot, failed] = tally(npass, ntot, failed, ['quality.', key], ok, err);
  end
  % subspaces: R(P) by E = ima(P); N(P) by Zrb = ker(P), and its images
  if isfield(ex, 'internal_forces_dim')
    [ok, err] = same_subspace(out.E, ex.internal_forces_basis, ex.internal_forces_dim);
    [npass, ntot, failed] = tally(npass, ntot, failed, 'internal_forces (R(P), dim)', ok, err);
  end
  if isfield(ex, 'rb_dim')
    [ok, err] = same_subspace(out.Zrb, field_or_empty(ex, 'rb_Zrb'), ex.rb_dim);
    [npass, ntot, failed] = tally(npass, ntot, failed, 'rb_Zrb (N(P), dim)', ok, err);
    if ex.rb_dim > 0
      [ok, err] = same_subspace(out.Urb, ex.rb_Urb, -1);
      [npass, ntot, failed] = tally(npass, ntot, failed, 'rb_Urb', ok, err);
      [ok, err] = same_subspace(out.Qrb, ex.rb_Qrb, -1);
      [npass, ntot, failed] = tally(npass, ntot, failed, 'rb_Qrb', ok, err);
    end
  end
end

% Whether expected.json's KEY holds a list (jsondecode makes [0] a scalar).
function b = is_list(ex_text, key)
  b = ~isempty(regexp(ex_text, ['"', key, '"\s*:\s*\['], 'once'));
end

function s = ifelse_str(c, a, b)
  if c, s = a; else, s = b; end
end

function n = file_name(p)
  [~, n, e] = fileparts(p);
  n = [n, e];
end

function v = field_or_empty(s, f)
  if isfield(s, f), v = s.(f); else, v = []; end
end

function [npass, ntot, failed] = tally(npass, ntot, failed, key, ok, err)
  fprintf('    %-36s %s  (%.2g)\n', key, ifelse_str(ok, 'ok', 'FAIL'), err);
  ntot = ntot + 1;
  if ok
    npass = npass + 1;
  else
    failed{end + 1} = sprintf('%s (%.3g)', key, err);
  end
end

function [ok, err] = close_enough(a, r)
  if isvector(a) && isvector(r), a = a(:); r = r(:); end
  if ~isequal(size(a), size(r))
    ok = false; err = Inf; return;
  end
  scale = max(1, max(abs(r(:))));
  err = max(abs(a(:) - r(:))) / scale;
  if isempty(err), err = 0; end
  ok = err <= 1e-6;
end

% Whether the columns of A span the subspace of B's columns; dim >= 0 is the
% expected dimension (R(P) or N(P)); -1: the dimension of B's span.
function [ok, err] = same_subspace(A, B, dim)
  pa = projector(A);
  pb = projector(B);
  if dim < 0, dim = rank_of(B); end
  if rank_of(A) ~= dim
    ok = false; err = Inf; return;
  end
  if dim == 0
    ok = true; err = 0; return;
  end
  if ~isequal(size(pa), size(pb))
    ok = false; err = Inf; return;
  end
  err = norm(pa - pb, 'fro');
  ok = err <= 1e-6;
end

function r = rank_of(A)
  if isempty(A), r = 0; return; end
  s = svd(A);
  r = sum(s > max(size(A)) * eps(max(s)) * 1e6);
end

function p = projector(A)
  if isempty(A) || rank_of(A) == 0, p = []; return; end
  [u, s, ~] = svd(A, 'econ');
  s = diag(s);
  u = u(:, s > max(size(A)) * eps(max(s)) * 1e6);
  p = u * u';
end
