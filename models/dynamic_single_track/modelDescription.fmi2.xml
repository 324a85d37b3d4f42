<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="2.0"
  modelName="dynamic_single_track"
  guid="{faa40bc2-b4f8-47a1-97c0-157c44ae72e3}"
  description="Dynamic single-track model at constant speed v: lateral and yaw dynamics with simplified Pacejka tyre forces F = mu Fz sin(C atan(B a - E (B a - atan(B a)))) on each axle (static loads), small-angle slip angles a_f = delta - beta - lf r/v, a_r = lr r/v - beta; dbeta/dt = (F_f + F_r)/(m v) - r, dr/dt = (lf F_f - lr F_r)/Iz, dx/dt = v cos(psi + beta), dy/dt = v sin(psi + beta), dpsi/dt = r. theta is the yaw angle psi. Below v_kinematic the kinematic single-track model about the centre of gravity. Each doStep of dt takes n = ceil(dt/integration_step - 1e-9) equal classic RK4 substeps of dt/n with delta held. Defaults: commonroad-vehicle-models vehicle 2 (BMW 320i)."
  generationTool="testbench"
  variableNamingConvention="flat"
  numberOfEventIndicators="0">

  <CoSimulation
    modelIdentifier="dynamic_single_track"
    canHandleVariableCommunicationStepSize="true"
    canInterpolateInputs="false"
    maxOutputDerivativeOrder="0"
    canRunAsynchronuously="false"
    canBeInstantiatedOnlyOncePerProcess="false"
    canNotUseMemoryManagementFunctions="false"
    canGetAndSetFMUstate="false"
    canSerializeFMUstate="false"
    providesDirectionalDerivative="false">
    <SourceFiles>
      <File name="model.c"/>
      <File name="model_api.c"/>
      <File name="fmi2_api.c"/>
    </SourceFiles>
  </CoSimulation>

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
    <!-- index 1 -->
    <ScalarVariable name="time" valueReference="0" causality="independent" variability="continuous" description="Simulation time">
      <Real unit="s"/>
    </ScalarVariable>
    <!-- index 2 -->
    <ScalarVariable name="x" valueReference="1" causality="output" variability="continuous" initial="calculated" description="Longitudinal position of the centre of gravity (starts at x0)">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- index 3 -->
    <ScalarVariable name="y" valueReference="2" causality="output" variability="continuous" initial="calculated" description="Lateral position of the centre of gravity (starts at y0)">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- index 4 -->
    <ScalarVariable name="theta" valueReference="3" causality="output" variability="continuous" initial="calculated" description="Yaw angle psi of the body relative to the road (starts at psi0); the velocity points along theta + beta">
      <Real unit="rad"/>
    </ScalarVariable>
    <!-- index 5 -->
    <ScalarVariable name="beta" valueReference="4" causality="output" variability="continuous" initial="calculated" description="Slip angle at the centre of gravity (starts at 0)">
      <Real unit="rad"/>
    </ScalarVariable>
    <!-- index 6 -->
    <ScalarVariable name="r" valueReference="5" causality="output" variability="continuous" initial="calculated" description="Yaw rate (starts at 0)">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <!-- index 7 -->
    <ScalarVariable name="ay" valueReference="6" causality="output" variability="continuous" initial="calculated" description="Lateral acceleration normal to the velocity, (F_f + F_r)/m, at the end of the last step (starts at 0)">
      <Real unit="m/s2"/>
    </ScalarVariable>
    <!-- index 8 -->
    <ScalarVariable name="delta" valueReference="7" causality="input" variability="continuous" description="Front wheel angle (held over each step)">
      <Real unit="rad" start="0"/>
    </ScalarVariable>
    <!-- index 9 -->
    <ScalarVariable name="v" valueReference="8" causality="parameter" variability="fixed" initial="exact" description="Constant speed of the centre of gravity">
      <Real unit="m/s" start="30"/>
    </ScalarVariable>
    <!-- index 10 -->
    <ScalarVariable name="m" valueReference="9" causality="parameter" variability="fixed" initial="exact" description="Vehicle mass, must be &gt; 0">
      <Real unit="kg" start="1093.2952334674046"/>
    </ScalarVariable>
    <!-- index 11 -->
    <ScalarVariable name="Iz" valueReference="10" causality="parameter" variability="fixed" initial="exact" description="Yaw moment of inertia, must be &gt; 0">
      <Real unit="kg.m2" start="1791.5995300122856"/>
    </ScalarVariable>
    <!-- index 12 -->
    <ScalarVariable name="lf" valueReference="11" causality="parameter" variability="fixed" initial="exact" description="Distance from the centre of gravity to the front axle, must be &gt; 0">
      <Real unit="m" start="1.1561957064"/>
    </ScalarVariable>
    <!-- index 13 -->
    <ScalarVariable name="lr" valueReference="12" causality="parameter" variability="fixed" initial="exact" description="Distance from the centre of gravity to the rear axle, must be &gt; 0">
      <Real unit="m" start="1.4227170936"/>
    </ScalarVariable>
    <!-- index 14 -->
    <ScalarVariable name="B" valueReference="13" causality="parameter" variability="fixed" initial="exact" description="Pacejka stiffness factor, must be &gt; 0; B C mu Fz is the axle cornering stiffness">
      <Real unit="1/rad" start="15.47203946601051"/>
    </ScalarVariable>
    <!-- index 15 -->
    <ScalarVariable name="C" valueReference="14" causality="parameter" variability="fixed" initial="exact" description="Pacejka shape factor, must be &gt; 0">
      <Real start="1.3507"/>
    </ScalarVariable>
    <!-- index 16 -->
    <ScalarVariable name="E" valueReference="15" causality="parameter" variability="fixed" initial="exact" description="Pacejka curvature factor">
      <Real start="-0.0074722"/>
    </ScalarVariable>
    <!-- index 17 -->
    <ScalarVariable name="mu" valueReference="16" causality="parameter" variability="fixed" initial="exact" description="Tyre-road friction coefficient, must be &gt;= 0: the peak axle force is mu Fz">
      <Real start="1"/>
    </ScalarVariable>
    <!-- index 18 -->
    <ScalarVariable name="g" valueReference="17" causality="parameter" variability="fixed" initial="exact" description="Gravitational acceleration, must be &gt; 0">
      <Real unit="m/s2" start="9.81"/>
    </ScalarVariable>
    <!-- index 19 -->
    <ScalarVariable name="x0" valueReference="18" causality="parameter" variability="fixed" initial="exact" description="Initial x">
      <Real unit="m" start="0"/>
    </ScalarVariable>
    <!-- index 20 -->
    <ScalarVariable name="y0" valueReference="19" causality="parameter" variability="fixed" initial="exact" description="Initial y (centre of the right lane)">
      <Real unit="m" start="2.5"/>
    </ScalarVariable>
    <!-- index 21 -->
    <ScalarVariable name="psi0" valueReference="20" causality="parameter" variability="fixed" initial="exact" description="Initial yaw angle">
      <Real unit="rad" start="0"/>
    </ScalarVariable>
    <!-- index 22 -->
    <ScalarVariable name="v_kinematic" valueReference="21" causality="parameter" variability="fixed" initial="exact" description="Below this speed (and when reversing) the kinematic single-track model is used instead of the tyre equations, which divide by v; must be &gt;= 0">
      <Real unit="m/s" start="1"/>
    </ScalarVariable>
    <!-- index 23 -->
    <ScalarVariable name="integration_step" valueReference="22" causality="parameter" variability="fixed" initial="exact" description="Largest internal RK4 step; a communication step dt is split into ceil(dt/integration_step - 1e-9) equal substeps">
      <Real unit="s" start="0.001"/>
    </ScalarVariable>
    <!-- index 24 -->
    <ScalarVariable name="fail_at_time" valueReference="23" causality="parameter" variability="tunable" initial="exact" description="Test only (fault injection): fmi2DoStep returns fmi2Error when its communication point t &gt;= fail_at_time; negative means never">
      <Real unit="s" start="-1"/>
    </ScalarVariable>
  </ModelVariables>

  <ModelStructure>
    <Outputs>
      <Unknown index="2" dependencies=""/>
      <Unknown index="3" dependencies=""/>
      <Unknown index="4" dependencies=""/>
      <Unknown index="5" dependencies=""/>
      <Unknown index="6" dependencies=""/>
      <Unknown index="7" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="2" dependencies="19"/>
      <Unknown index="3" dependencies="20"/>
      <Unknown index="4" dependencies="21"/>
      <Unknown index="5" dependencies=""/>
      <Unknown index="6" dependencies=""/>
      <Unknown index="7" dependencies=""/>
    </InitialUnknowns>
  </ModelStructure>

</fmiModelDescription>
