<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="3.0"
  modelName="dynamic_single_track"
  instantiationToken="{faa40bc2-b4f8-47a1-97c0-157c44ae72e3}"
  description="Dynamic single-track model at constant speed v: lateral and yaw dynamics with simplified Pacejka tyre forces F = mu Fz sin(C atan(B a - E (B a - atan(B a)))) on each axle (static loads), small-angle slip angles a_f = delta - beta - lf r/v, a_r = lr r/v - beta; dbeta/dt = (F_f + F_r)/(m v) - r, dr/dt = (lf F_f - lr F_r)/Iz, dx/dt = v cos(psi + beta), dy/dt = v sin(psi + beta), dpsi/dt = r. theta is the yaw angle psi. Below v_kinematic the kinematic single-track model about the centre of gravity. Each doStep of dt takes n = ceil(dt/integration_step - 1e-9) equal classic RK4 substeps of dt/n with delta held. Defaults: commonroad-vehicle-models vehicle 2 (BMW 320i)."
  generationTool="testbench"
  variableNamingConvention="flat">

  <CoSimulation
    modelIdentifier="dynamic_single_track"
    canHandleVariableCommunicationStepSize="true"
    canBeInstantiatedOnlyOncePerProcess="false"
    canGetAndSetFMUState="false"
    canSerializeFMUState="false"
    providesDirectionalDerivatives="false"
    providesAdjointDerivatives="false"
    hasEventMode="false"
    providesIntermediateUpdate="false"
    mightReturnEarlyFromDoStep="false"
    canReturnEarlyAfterIntermediateUpdate="false"
    maxOutputDerivativeOrder="0"/>

  <UnitDefinitions>
    <Unit name="s"><BaseUnit s="1"/></Unit>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="m/s2"><BaseUnit m="1" s="-2"/></Unit>
    <Unit name="rad"><BaseUnit rad="1"/></Unit>
    <Unit name="rad/s"><BaseUnit rad="1" s="-1"/></Unit>
    <Unit name="1/rad"><BaseUnit rad="-1"/></Unit>
    <Unit name="kg"><BaseUnit kg="1"/></Unit>
    <Unit name="kg.m2"><BaseUnit kg="1" m="2"/></Unit>
  </UnitDefinitions>

  <LogCategories>
    <Category name="logStatusError" description="Errors (always reported)"/>
    <Category name="logCalls" description="Every FMI call (only with debug logging on)"/>
  </LogCategories>

  <DefaultExperiment startTime="0" stopTime="12" stepSize="0.01"/>

  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous" unit="s" description="Simulation time"/>
    <Float64 name="x" valueReference="1" causality="output" variability="continuous" initial="calculated" unit="m" description="Longitudinal position of the centre of gravity (starts at x0)"/>
    <Float64 name="y" valueReference="2" causality="output" variability="continuous" initial="calculated" unit="m" description="Lateral position of the centre of gravity (starts at y0)"/>
    <Float64 name="theta" valueReference="3" causality="output" variability="continuous" initial="calculated" unit="rad" description="Yaw angle psi of the body relative to the road (starts at psi0); the velocity points along theta + beta"/>
    <Float64 name="beta" valueReference="4" causality="output" variability="continuous" initial="calculated" unit="rad" description="Slip angle at the centre of gravity (starts at 0)"/>
    <Float64 name="r" valueReference="5" causality="output" variability="continuous" initial="calculated" unit="rad/s" description="Yaw rate (starts at 0)"/>
    <Float64 name="ay" valueReference="6" causality="output" variability="continuous" initial="calculated" unit="m/s2" description="Lateral acceleration normal to the velocity, (F_f + F_r)/m, at the end of the last step (starts at 0)"/>
    <Float64 name="delta" valueReference="7" causality="input" variability="continuous" start="0" unit="rad" description="Front wheel angle (held over each step)"/>
    <Float64 name="v" valueReference="8" causality="parameter" variability="fixed" start="30" unit="m/s" description="Constant speed of the centre of gravity"/>
    <Float64 name="m" valueReference="9" causality="parameter" variability="fixed" start="1093.2952334674046" unit="kg" description="Vehicle mass, must be &gt; 0"/>
    <Float64 name="Iz" valueReference="10" causality="parameter" variability="fixed" start="1791.5995300122856" unit="kg.m2" description="Yaw moment of inertia, must be &gt; 0"/>
    <Float64 name="lf" valueReference="11" causality="parameter" variability="fixed" start="1.1561957064" unit="m" description="Distance from the centre of gravity to the front axle, must be &gt; 0"/>
    <Float64 name="lr" valueReference="12" causality="parameter" variability="fixed" start="1.4227170936" unit="m" description="Distance from the centre of gravity to the rear axle, must be &gt; 0"/>
    <Float64 name="B" valueReference="13" causality="parameter" variability="fixed" start="15.47203946601051" unit="1/rad" description="Pacejka stiffness factor, must be &gt; 0; B C mu Fz is the axle cornering stiffness"/>
    <Float64 name="C" valueReference="14" causality="parameter" variability="fixed" start="1.3507" description="Pacejka shape factor, must be &gt; 0"/>
    <Float64 name="E" valueReference="15" causality="parameter" variability="fixed" start="-0.0074722" description="Pacejka curvature factor"/>
    <Float64 name="mu" valueReference="16" causality="parameter" variability="fixed" start="1" description="Tyre-road friction coefficient, must be &gt;= 0: the peak axle force is mu Fz"/>
    <Float64 name="g" valueReference="17" causality="parameter" variability="fixed" start="9.81" unit="m/s2" description="Gravitational acceleration, must be &gt; 0"/>
    <Float64 name="x0" valueReference="18" causality="parameter" variability="fixed" start="0" unit="m" description="Initial x"/>
    <Float64 name="y0" valueReference="19" causality="parameter" variability="fixed" start="2.5" unit="m" description="Initial y (centre of the right lane)"/>
    <Float64 name="psi0" valueReference="20" causality="parameter" variability="fixed" start="0" unit="rad" description="Initial yaw angle"/>
    <Float64 name="v_kinematic" valueReference="21" causality="parameter" variability="fixed" start="1" unit="m/s" description="Below this speed (and when reversing) the kinematic single-track model is used instead of the tyre equations, which divide by v; must be &gt;= 0"/>
    <Float64 name="integration_step" valueReference="22" causality="parameter" variability="fixed" start="0.001" unit="s" description="Largest internal RK4 step; a communication step dt is split into ceil(dt/integration_step - 1e-9) equal substeps"/>
    <Float64 name="fail_at_time" valueReference="23" causality="parameter" variability="tunable" start="-1" unit="s" description="Test only (fault injection): fmi3DoStep returns fmi3Error when its communication point t &gt;= fail_at_time; negative means never"/>
  </ModelVariables>

  <ModelStructure>
    <Output valueReference="1" dependencies=""/>
    <Output valueReference="2" dependencies=""/>
    <Output valueReference="3" dependencies=""/>
    <Output valueReference="4" dependencies=""/>
    <Output valueReference="5" dependencies=""/>
    <Output valueReference="6" dependencies=""/>
    <InitialUnknown valueReference="1" dependencies="18"/>
    <InitialUnknown valueReference="2" dependencies="19"/>
    <InitialUnknown valueReference="3" dependencies="20"/>
    <InitialUnknown valueReference="4" dependencies=""/>
    <InitialUnknown valueReference="5" dependencies=""/>
    <InitialUnknown valueReference="6" dependencies=""/>
  </ModelStructure>

</fmiModelDescription>
