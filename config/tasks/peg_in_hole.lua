-- Peg-in-hole task (thesis chapters 6-7) for the KUKA KR6 R900 sixx, in eTaSL Lua with geometric3.
--
-- The Lua twin of peg_in_hole.py: the same groups, monitors (and e_event payloads), inputs,
-- outputs, mates and control laws; its docstring explains the task. test/test_lua_tasks.py runs
-- both on the same cycles and compares the final states (within 1e-9). Selected by
-- `roslaunch etasl_ros_control smach_peg.launch task_language:=lua`.
--
-- Optional global `task_params` (a table) overrides entries of P, as the Python file's DEFAULTS.
-- The cell geometry below is config/peg_layout.yaml's (a Lua task reads no YAML); the test
-- compares the hole and peg frames of both files, so a layout change that misses this file fails.
--
-- Frames, all in base_link: T_tip = URDF link peg_tip (z along the peg axis out of the gripper),
-- peg<i>_frame (input: tip centre, z towards the tip), block_frame (input: bar frame; hole i =
-- block * T_bar_hole_i, entry centre, z into the hole).
require("context")
require("geometric3")

-- [m] tip within this of the grasp pose: the fingers are around the peg (see peg_in_hole.py CLOSE_RADIUS)
CLOSE_RADIUS = 0.010

P = {
    urdf = nil,                   -- URDF file if not read from the parameter /robot_description
    n_pegs = 5,
    pickup_height = 0.045,        -- [m] tip above the peg's tip at pickup line-up: the open pads' lower
                                  -- ends (89 mm above the tip) clear the 120 mm peg's top by 14 mm (MuJoCo)
    lift_height = 0.045,          -- [m] lift above the grasp pose
    approach_height = 0.005,      -- [m] tip above the hole entry at insertion line-up
    retract_height = 0.02,        -- [m] tip above the hole entry after retract
    gripper_clearance = 0.06,     -- [m] hard lower bound of link ee above the table top
    K = 40.0,                     -- [1/s] gain of the linear tail (times speed)
    vmax = 1.0,                   -- [m/s] Cartesian cap; [1/s] on the Gibbs rows
    amax = 3.0,                   -- [m/s^2]; [1/s^2] on the Gibbs rows
    insert_vmax = 0.15,           -- [m/s] axial speed while inserting
    insert_amax = 2.0,            -- [m/s^2]
    insert_lateral_weight = 200.0,
    home_deg = {0.0, -90.0, 90.0, 0.0, 90.0, 0.0},
    joint_vmax = 1.1, joint_amax = 9.0,   -- home law caps [rad/s], [rad/s^2]
    via_tol = 0.003,              -- [m] via points blend into the next group
    grasp_tol = 5e-6,             -- [m] close-in done
    lineup_lateral_tol = 3e-6,    -- [m] insertion line-up: tip from the hole axis
    lineup_axial_tol = 5e-4,      -- [m] insertion line-up: along the hole axis
    lineup_tilt_tol = 2e-5,       -- [rad] insertion line-up: tip axis vs hole axis
    depth_tol = 1e-5,             -- [m] insert done
    home_tol = 1e-3,              -- [rad]
    force_cap = 40.0,             -- [N] axial load that stops the insertion
    force_limit = 48.0,           -- [N] in-QP limit of the load
    contact_stiffness = 2.0e4,    -- [N/m] model stiffness of the force constraint
    K_force = 60.0,               -- [1/s]
    payload_mass = 1.2,           -- [kg] gripper + peg below the sensor
    -- force-guided search (when the tip meets the surface outside the chamfer)
    search = true,                -- false: a blocked tip only ends by the force cap
    contact_force = 30.0,         -- [N] axial load that means "on the surface" (above an h6 fit's friction) ...
    contact_depth = 0.25e-3,      -- [m] ... while the peg's tip (robot tip less f_ax / contact_stiffness)
                                  -- is less deep than this
    search_push = 5.0,            -- [N] axial push on the surface during the spiral
    search_pitch = 0.6e-3,        -- [m] radial step per turn (below the chamfers' capture)
    search_speed = 0.01,          -- [m/s] path speed along the spiral
    search_radius = 3.0e-3,       -- [m] spiral radius at which the search gives up (retry from line-up)
    search_found_depth = 0.8e-3,  -- [m] tip depth below the entry that means "found: in the hole"
    -- compliant insertion (the physics world's; see peg_in_hole.py): turn about the tip with the measured
    -- moment, push at most compliant_push, compliant_vmax, done by the peg's depth, timeout -> retry
    compliant_insert = false,
    compliant_vmax = 0.03,        -- [m/s] axial speed
    compliant_push = 35.0,        -- [N] in-QP limit of the axial load (above contact_force, below force_cap)
    compliant_timeout = 3.0,      -- [s] insert_i without reaching the depth: back to the line-up (a retry)
    compliant_depth_tol = 1e-4,   -- [m] insert done: the peg's tip this close to the depth target
    insert_rot_stiffness = 12000.0,  -- [N m/rad] model stiffness of the moment rows
}
if task_params then
    for k, v in pairs(task_params) do
        if P[k] == nil and k ~= "urdf" then error("task_params: unknown parameter '" .. k .. "'") end
        P[k] = v
    end
end

-- cell layout (config/peg_layout.yaml): bar and rack frames, holes and slots along their x axes
LAYOUT = {
    n_holes = 5,
    bar_xyz = {0.62, -0.125, 0.04}, bar_rpy = {0.0, 0.0, 1.5707963267948966},
    first_hole_x = 0.025, hole_pitch = 0.05,
    rack_xyz = {0.45, -0.125, 0.03}, rack_rpy = {0.0, 0.0, 1.5707963267948966},
    first_slot_x = 0.025, slot_pitch = 0.05, slot_depth = 0.015,
    table_top_z = 0.0,
    depth_target = 0.015,         -- [m] insertion depth
}
local N = P.n_pegs
if N < 1 or N > LAYOUT.n_holes then error("n_pegs must be in 1.." .. LAYOUT.n_holes .. ", got " .. N) end

local function pose(xyz, rpy)
    return Frame(Rotation.RPY(rpy[1], rpy[2], rpy[3]), Vector(xyz[1], xyz[2], xyz[3]))
end
local T_base_bar = pose(LAYOUT.bar_xyz, LAYOUT.bar_rpy)
local T_base_rack = pose(LAYOUT.rack_xyz, LAYOUT.rack_rpy)
T_bar_holes = {}      -- hole i in the bar frame: entry centre, z into the hole
T_base_pegs = {}      -- a peg standing in slot i: tip centre (slot bottom), z down the peg axis
for i = 1, LAYOUT.n_holes do
    T_bar_holes[i] = Frame(Rotation.RPY(pi, 0.0, 0.0), Vector(LAYOUT.first_hole_x + (i - 1) * LAYOUT.hole_pitch, 0, 0))
    local slot = T_base_rack * Frame(Rotation.RPY(pi, 0.0, 0.0),
                                     Vector(LAYOUT.first_slot_x + (i - 1) * LAYOUT.slot_pitch, 0, 0))
    T_base_pegs[i] = Frame(rotation(slot), origin(slot) + unit_z(rotation(slot)) * LAYOUT.slot_depth)
end
local depth_target = LAYOUT.depth_target

-- robot ----------------------------------------------------------------------------------------
local u = UrdfExpr()
if P.urdf then u:readFromFile(P.urdf) else u:readFromParam("/robot_description") end
u:addTransform("tip", "peg_tip", "base_link")
u:addTransform("ee", "ee", "base_link")
u:addTransform("ft", "ft_frame", "base_link")
local r = u:getExpressions(ctx)
local T_tip, T_ee, T_ft = r.tip, r.ee, r.ft
local p_tip, z_tip = origin(T_tip), unit_z(rotation(T_tip))

-- inputs ---------------------------------------------------------------------------------------
local speed = ctx:createInputChannelScalar("speed", 1.0)
local peg_frames = {}
for i = 1, 5 do
    peg_frames[i] = ctx:createInputChannelFrame("peg" .. i .. "_frame", T_base_pegs[i])
end
local block = ctx:createInputChannelFrame("block_frame", T_base_bar)
local netft = ctx:createInputChannelWrench("netft_data")

local K = speed * P.K
local hole_frames = {}
for i = 1, 5 do hole_frames[i] = block * constant(T_bar_holes[i]) end

-- outputs --------------------------------------------------------------------------------------
ctx:setOutputExpression("ee_frame", T_ee)
for i = 1, 5 do ctx:setOutputExpression("peg_hole_" .. i, hole_frames[i]) end
ctx:setOutputExpression("netft_transform", T_ft)

-- mates ----------------------------------------------------------------------------------------
local function law(t, vmax, amax)
    -- gain, time-optimal law and its caps: vmax [unit/s], amax [unit/s^2]
    t.context = ctx
    t.K = K
    t.controller = "time_optimal"
    t.max_velocity = vmax or P.vmax
    t.max_acceleration = amax or P.amax
    return t
end

-- tip axis concentric with the axis through ref_p; tip `standoff` [m] along `axis` from ref_p
-- (Distance_point_plane, ALIGNED for > 0, ANTI_ALIGNED for < 0; Coincident_point_plane for 0).
-- Returns the goal point [m] (base frame).
local function place(name, ref_p, axis, standoff, axial_vmax, axial_amax, weight)
    Concentric(law{name = name .. ".concentric", weight = weight or 1.0, point_a = ref_p, dir_a = axis,
                   point_b = p_tip, dir_b = z_tip, alignment = ALIGNED})
    if standoff == 0.0 then
        Coincident_point_plane(law({name = name .. ".plane", point_a = p_tip, point_b = ref_p, dir_b = axis},
                                   axial_vmax, axial_amax))
    else
        Distance_point_plane(law({name = name .. ".plane", point_a = p_tip, point_b = ref_p, dir_b = axis,
                                  distance = math.abs(standoff),
                                  side = (standoff > 0) and ALIGNED or ANTI_ALIGNED}, axial_vmax, axial_amax))
    end
    return ref_p + axis * standoff
end

local function exit_monitor(name, expr, bounds, argument)
    Monitor{context = ctx, name = name, expr = expr, lower = bounds.lower, upper = bounds.upper,
            actionname = "exit", argument = argument}
end

-- search_i: an Archimedean spiral on the entry plane around the tip's position at activation, at
-- search_speed along the path, pushing search_push [N] on the surface (force row, the insert's
-- latched bias); found -> insert_i again (its axis latched there); beyond search_radius or the
-- force cap -> back to insertion_lineup_i (a retry)
function search_group(i, ph, zh, xh, yh, f_ax, depth)
    local t0 = initial_value(time, time)
    local tau0 = 0.02                           -- [s] start a little way out (no infinite start rate)
    local theta = sqrt(4.0 * math.pi * P.search_speed * (time - t0 + tau0) / P.search_pitch)
    local r = P.search_pitch / (2.0 * math.pi) * theta
    local p_act = initial_value(time, p_tip)
    local centre = p_act - zh * dot(p_act - ph, zh)
    local target = centre + xh * (r * cos(theta)) + yh * (r * sin(theta))
    Concentric(law{name = "search_" .. i .. ".concentric", weight = P.insert_lateral_weight, point_a = target,
                   dir_a = zh, point_b = p_tip, dir_b = z_tip, alignment = ALIGNED})
    Constraint{context = ctx, name = "search_" .. i .. "_push", model = depth * P.contact_stiffness, meas = f_ax,
               target = P.search_push, K = P.K_force, weight = 10.0}
    local theta_max = 2.0 * math.pi * P.search_radius / P.search_pitch
    local t_max = theta_max ^ 2 * P.search_pitch / (4.0 * math.pi * P.search_speed) - tau0
    exit_monitor("search_" .. i .. "_found", depth, {upper = P.search_found_depth},
                 "-global.search_" .. i .. " +global.insert_" .. i)
    exit_monitor("search_" .. i .. "_give_up", time - t0, {upper = t_max},
                 "-global.search_" .. i .. " +global.insertion_lineup_" .. i)
    exit_monitor("search_" .. i .. "_force_cap", f_ax, {upper = P.force_cap},
                 "-global.search_" .. i .. " +global.insertion_lineup_" .. i)
end

-- insert_i with compliant_insert (peg_in_hole.py insert_compliant): the tip on the insertion axis; the peg's
-- tip depth (robot tip less f_ax / contact_stiffness) to depth_target at compliant_vmax; the load under
-- compliant_push; the tip's tilt about the tool's latched x and y axes follows the moment about the tip
-- (M_tip = M_ft - r x F, bias latched); done by the peg's depth, compliant_timeout -> back to the line-up
function insert_compliant(i, ref, zh, R_ft, f_ax, depth)
    Coincident_point_line(law{name = "insert_" .. i .. ".axis", weight = P.insert_lateral_weight, point_a = p_tip,
                              point_b = ref, dir_b = zh})
    local depth_peg = depth - f_ax / P.contact_stiffness
    Constraint{context = ctx, name = "insert_" .. i .. ".depth", model = depth, meas = depth_peg, target = depth_target,
               K = K, controller = "time_optimal", max_velocity = P.compliant_vmax, max_acceleration = P.insert_amax}
    Constraint{context = ctx, name = "insert_" .. i .. "_force_limit", model = depth * P.contact_stiffness,
               meas = f_ax, target_upper = P.compliant_push, K = P.K_force, weight = 10.0}
    local lever = dot(p_tip - origin(T_ft), unit_z(R_ft))        -- [m] ft_frame -> tip along the tool axis
    local f, m = force(netft), torque(netft)
    local m_x = coord_x(m) + lever * coord_y(f)                  -- moment about the tip, ft_frame axes [N m]
    local m_y = coord_y(m) - lever * coord_x(f)
    local x0 = initial_value(time, unit_x(R_ft))
    local y0 = initial_value(time, unit_y(R_ft))
    local k = P.insert_rot_stiffness
    -- a tilt about x0 turns z towards -y0, about y0 towards +x0
    Constraint{context = ctx, name = "insert_" .. i .. "_moment_x", model = -k * dot(z_tip, y0),
               meas = -(m_x - initial_value(time, m_x)), target = 0.0, K = P.K_force, weight = 10.0}
    Constraint{context = ctx, name = "insert_" .. i .. "_moment_y", model = k * dot(z_tip, x0),
               meas = -(m_y - initial_value(time, m_y)), target = 0.0, K = P.K_force, weight = 10.0}
    exit_monitor("insert_" .. i .. "_done", abs(depth_peg - depth_target), {lower = P.compliant_depth_tol},
                 "-global.insert_" .. i .. " +global.hold")
    local t0 = initial_value(time, time)
    exit_monitor("insert_" .. i .. "_timeout", time - t0, {upper = P.compliant_timeout},
                 "-global.insert_" .. i .. " +global.insertion_lineup_" .. i)
end

-- global: gripper above the table (hard) -------------------------------------------------------
Constraint{context = ctx, name = "gripper_above_table",
           expr = signed_distance_point_plane(origin(T_ee), vector(0.0, 0.0, LAYOUT.table_top_z),
                                              vector(0.0, 0.0, 1.0)),
           target_lower = P.gripper_clearance, priority = 1, K = 10.0}

-- hold: keep the tip frame latched at activation -----------------------------------------------
ctx:pushGroup("hold")
Constraint{context = ctx, name = "hold", expr = T_tip, target = initial_value(time, T_tip), K = K, weight = 1.0,
           controller = "time_optimal", max_velocity = 0.2, max_acceleration = 2.0}
ctx:popGroup()

for i = 1, N do
    local Pg = peg_frames[i]
    local pp, zp = origin(Pg), unit_z(rotation(Pg))
    local H = hole_frames[i]
    local ph, zh = origin(H), unit_z(rotation(H))
    local nxt = (i < N) and ("pickup_lineup_" .. (i + 1)) or "home"

    ctx:pushGroup("pickup_lineup_" .. i)
    local goal = place("pickup_lineup_" .. i, pp, zp, -P.pickup_height)
    exit_monitor("pickup_lineup_" .. i .. "_done", distance_point_point(p_tip, goal), {lower = P.via_tol},
                 "-global.pickup_lineup_" .. i .. " +global.pickup_closein_" .. i)
    ctx:popGroup()

    ctx:pushGroup("pickup_closein_" .. i)
    goal = place("pickup_closein_" .. i, pp, zp, 0.0)
    exit_monitor("pickup_closein_" .. i .. "_done", distance_point_point(p_tip, goal), {lower = P.grasp_tol},
                 "-global.pickup_closein_" .. i .. " +global.hold")
    -- the peg is between the fingers (no switch): the sequence starts closing the gripper
    Monitor{context = ctx, name = "pickup_closein_" .. i .. "_around", expr = distance_point_point(p_tip, goal),
            lower = P.close_radius or CLOSE_RADIUS, actionname = "fingers_around_" .. i}
    ctx:popGroup()

    ctx:pushGroup("lift_" .. i)
    goal = place("lift_" .. i, pp, zp, -P.lift_height)
    exit_monitor("lift_" .. i .. "_done", distance_point_point(p_tip, goal), {lower = P.via_tol},
                 "-global.lift_" .. i .. " +global.insertion_lineup_" .. i)
    ctx:popGroup()

    ctx:pushGroup("insertion_lineup_" .. i)
    goal = place("insertion_lineup_" .. i, ph, zh, -P.approach_height)
    local score = maximum(maximum(distance_point_line(p_tip, ph, zh) / P.lineup_lateral_tol,
                                  distance_point_plane(p_tip, goal, zh) / P.lineup_axial_tol),
                          angle_line_line(z_tip, zh) / P.lineup_tilt_tol)
    exit_monitor("insertion_lineup_" .. i .. "_done", score, {lower = 1.0},
                 "-global.insertion_lineup_" .. i .. " +global.insert_" .. i)
    ctx:popGroup()

    ctx:pushGroup("insert_" .. i)
    -- the insertion axis goes through the tip's lateral position at activation (line-up or found position)
    local p_act = initial_value(time, p_tip)
    local ref = p_act - zh * dot(p_act - ph, zh)
    -- axial load on the tool [N], > 0 when pushing in: bias latched at activation, gravity compensated
    local g_ft = inv(rotation(T_ft)) * vector(0.0, 0.0, -9.81 * P.payload_mass)   -- payload weight in ft_frame
    local fz_meas = coord_z(force(netft))
    local f_ax = -(fz_meas - initial_value(time, fz_meas)) + (coord_z(g_ft) - initial_value(time, coord_z(g_ft)))
    local depth = signed_distance_point_plane(p_tip, ph, zh)
    if P.compliant_insert then
        insert_compliant(i, ref, zh, rotation(T_ft), f_ax, depth)
    else
        goal = place("insert_" .. i, ref, zh, depth_target, P.insert_vmax, P.insert_amax, P.insert_lateral_weight)
        Constraint{context = ctx, name = "insert_" .. i .. "_force_limit", model = depth * P.contact_stiffness,
                   meas = f_ax, target_upper = P.force_limit, K = P.K_force, weight = 10.0}
        exit_monitor("insert_" .. i .. "_done", distance_point_plane(p_tip, goal, zh), {lower = P.depth_tol},
                     "-global.insert_" .. i .. " +global.hold")
    end
    exit_monitor("insert_" .. i .. "_force_cap", f_ax, {upper = P.force_cap},
                 "-global.insert_" .. i .. " +global.insertion_lineup_" .. i)
    if P.search then
        -- on the surface: load above contact_force while the peg's tip is not yet contact_depth deep
        local depth_peg = depth - f_ax / P.contact_stiffness
        local on_surface = minimum(f_ax / P.contact_force, 1.0 + (P.contact_depth - depth_peg) / P.contact_depth)
        exit_monitor("insert_" .. i .. "_contact", on_surface, {upper = 1.0},
                     "-global.insert_" .. i .. " +global.search_" .. i)
    end
    ctx:popGroup()

    if P.search then
        ctx:pushGroup("search_" .. i)
        search_group(i, ph, zh, unit_x(rotation(H)), unit_y(rotation(H)), f_ax, depth)
        ctx:popGroup()
    end

    ctx:pushGroup("retract_" .. i)
    goal = place("retract_" .. i, ph, zh, -P.retract_height)
    exit_monitor("retract_" .. i .. "_done", distance_point_point(p_tip, goal), {lower = P.via_tol},
                 "-global.retract_" .. i .. " +global." .. nxt)
    ctx:popGroup()
end

ctx:pushGroup("home")
local err = nil
for j = 1, 6 do
    local name = "joint_a" .. j
    local qj, hj = ctx:getScalarExpr(name), P.home_deg[j] * (math.pi / 180.0)
    Constraint{context = ctx, name = "home_" .. name, expr = qj, target = hj, K = K, weight = 1.0,
               controller = "time_optimal", max_velocity = P.joint_vmax, max_acceleration = P.joint_amax}
    local e = abs(qj - hj)
    err = err and maximum(err, e) or e
end
exit_monitor("home_done", err, {lower = P.home_tol}, "-global.home +global.hold")
ctx:popGroup()
