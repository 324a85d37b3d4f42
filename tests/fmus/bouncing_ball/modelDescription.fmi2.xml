<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="2.0"
  modelName="bouncing_ball"
  guid="{3b7c0d6e-5f2a-4c1b-9e8d-bouncing-ball-01}"
  description="Bouncing ball for Model Exchange event tests: state events (bounces), a time event (push at t_push), step events on request; strict about the calling sequence."
  generationTool="testbench tests"
  variableNamingConvention="flat"
  numberOfEventIndicators="1">

  <ModelExchange modelIdentifier="bouncing_ball" canNotUseMemoryManagementFunctions="true">
    <SourceFiles>
      <File name="bouncing_ball.c"/>
    </SourceFiles>
  </ModelExchange>

  <UnitDefinitions>
    <Unit name="s"><BaseUnit s="1"/></Unit>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="m/s2"><BaseUnit m="1" s="-2"/></Unit>
  </UnitDefinitions>

  <DefaultExperiment startTime="0" stopTime="3" stepSize="0.01"/>

  <ModelVariables>
    <!-- 1 --><ScalarVariable name="time" valueReference="0" causality="independent" variability="continuous"><Real unit="s"/></ScalarVariable>
    <!-- 2 --><ScalarVariable name="h" valueReference="1" causality="output" variability="continuous" initial="exact" description="Height"><Real unit="m" start="1" reinit="true"/></ScalarVariable>
    <!-- 3 --><ScalarVariable name="der(h)" valueReference="2" causality="local" variability="continuous" initial="calculated"><Real unit="m/s" derivative="2"/></ScalarVariable>
    <!-- 4 --><ScalarVariable name="v" valueReference="3" causality="output" variability="continuous" initial="exact" description="Velocity, upwards"><Real unit="m/s" start="0" reinit="true"/></ScalarVariable>
    <!-- 5 --><ScalarVariable name="der(v)" valueReference="4" causality="local" variability="continuous" initial="calculated"><Real unit="m/s2" derivative="4"/></ScalarVariable>
    <!-- 6 --><ScalarVariable name="g" valueReference="5" causality="parameter" variability="fixed" initial="exact"><Real unit="m/s2" start="9.81"/></ScalarVariable>
    <!-- 7 --><ScalarVariable name="e" valueReference="6" causality="parameter" variability="fixed" initial="exact" description="Coefficient of restitution"><Real start="0.7"/></ScalarVariable>
    <!-- 8 --><ScalarVariable name="v_min" valueReference="7" causality="parameter" variability="fixed" initial="exact" description="Rebound speed below which the ball rests"><Real unit="m/s" start="0.5"/></ScalarVariable>
    <!-- 9 --><ScalarVariable name="t_push" valueReference="8" causality="parameter" variability="fixed" initial="exact" description="Time event: v += push at t_push (negative: never)"><Real unit="s" start="-1"/></ScalarVariable>
    <!-- 10 --><ScalarVariable name="push" valueReference="9" causality="parameter" variability="fixed" initial="exact"><Real unit="m/s" start="2"/></ScalarVariable>
    <!-- 11 --><ScalarVariable name="step_event_every" valueReference="10" causality="parameter" variability="fixed" initial="exact" description="Every n-th completedIntegratorStep asks for event mode (0: never)"><Real start="0"/></ScalarVariable>
    <!-- 12 --><ScalarVariable name="bounces" valueReference="11" causality="output" variability="discrete" initial="calculated"><Real/></ScalarVariable>
    <!-- 13 --><ScalarVariable name="step_events_requested" valueReference="12" causality="output" variability="discrete" initial="calculated"><Real/></ScalarVariable>
    <!-- 14 --><ScalarVariable name="step_events_served" valueReference="13" causality="output" variability="discrete" initial="calculated"><Real/></ScalarVariable>
    <!-- 15 --><ScalarVariable name="z" valueReference="14" causality="local" variability="continuous" initial="calculated" description="Event indicator: h, or 1 when resting"><Real unit="m"/></ScalarVariable>
  </ModelVariables>

  <ModelStructure>
    <Outputs>
      <Unknown index="2" dependencies="2"/>
      <Unknown index="4" dependencies="4"/>
      <Unknown index="12" dependencies=""/>
      <Unknown index="13" dependencies=""/>
      <Unknown index="14" dependencies=""/>
    </Outputs>
    <Derivatives>
      <Unknown index="3" dependencies="4"/>
      <Unknown index="5" dependencies=""/>
    </Derivatives>
    <InitialUnknowns>
      <Unknown index="3" dependencies="4"/>
      <Unknown index="5" dependencies="6"/>
      <Unknown index="12" dependencies=""/>
      <Unknown index="13" dependencies=""/>
      <Unknown index="14" dependencies=""/>
    </InitialUnknowns>
  </ModelStructure>

</fmiModelDescription>
