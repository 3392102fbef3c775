<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="WheelPendulum" guid="{c3e77aef-6f59-5545-174f-474ddadc8917}" description="Pendulum-driven rolling, jumping wheel (hoop with a motor-driven internal pendulum): rolling and flight, lift-off and landing located in time" generationTool="wheelbot fmu 0.1.0" variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="WheelPendulum" needsExecutionTool="false" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false"/>
  <UnitDefinitions>
    <Unit name="1">
      <BaseUnit/>
    </Unit>
    <Unit name="m">
      <BaseUnit m="1"/>
    </Unit>
    <Unit name="s">
      <BaseUnit s="1"/>
    </Unit>
    <Unit name="rad">
      <BaseUnit rad="1"/>
    </Unit>
    <Unit name="m/s">
      <BaseUnit m="1" s="-1"/>
    </Unit>
    <Unit name="rad/s">
      <BaseUnit s="-1" rad="1"/>
    </Unit>
    <Unit name="m/s2">
      <BaseUnit m="1" s="-2"/>
    </Unit>
    <Unit name="kg">
      <BaseUnit kg="1"/>
    </Unit>
    <Unit name="kg.m2">
      <BaseUnit kg="1" m="2"/>
    </Unit>
    <Unit name="N">
      <BaseUnit kg="1" m="1" s="-2"/>
    </Unit>
    <Unit name="N.m">
      <BaseUnit kg="1" m="2" s="-2"/>
    </Unit>
    <Unit name="J">
      <BaseUnit kg="1" m="2" s="-2"/>
    </Unit>
    <Unit name="A">
      <BaseUnit A="1"/>
    </Unit>
    <Unit name="N.m.s/rad">
      <BaseUnit kg="1" m="2" s="-1" rad="-1"/>
    </Unit>
    <Unit name="N.m/A">
      <BaseUnit kg="1" m="2" s="-2" A="-1"/>
    </Unit>
    <Unit name="tick">
      <BaseUnit rad="1" factor="0.0007669903939428206"/>
    </Unit>
    <Unit name="tick/s">
      <BaseUnit s="-1" rad="1" factor="0.0007669903939428206"/>
    </Unit>
    <Unit name="A/tick">
      <BaseUnit A="1" rad="-1" factor="1303.7972938088067"/>
    </Unit>
    <Unit name="A/(tick/s)">
      <BaseUnit s="1" A="1" rad="-1" factor="1303.7972938088067"/>
    </Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logEvents" description="Lift-off, apex and landing, with their time and position"/>
    <Category name="logStatusWarning" description="Calls that return fmi2Warning"/>
    <Category name="logStatusDiscard" description="Calls that return fmi2Discard (the run ends at the first landing)"/>
    <Category name="logStatusError" description="Calls that return fmi2Error, and why"/>
    <Category name="logAll" description="Every message"/>
  </LogCategories>
  <DefaultExperiment startTime="0.0" stopTime="8.0" tolerance="1e-9" stepSize="0.001"/>
  <ModelVariables>
    <ScalarVariable name="m_o" valueReference="0" description="Hoop mass" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg" min="1e-6" max="10000.0" start="0.475"/>
    </ScalarVariable>
    <ScalarVariable name="m_p" valueReference="1" description="Pendulum point mass" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg" min="1e-9" max="10000.0" start="0.125"/>
    </ScalarVariable>
    <ScalarVariable name="R" valueReference="2" description="Hoop radius" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" min="0.001" max="10.0" start="0.076"/>
    </ScalarVariable>
    <ScalarVariable name="l_p" valueReference="3" description="Pendulum arm length (shorter than R)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" min="1e-6" max="10.0" start="0.051"/>
    </ScalarVariable>
    <ScalarVariable name="I_o" valueReference="4" description="Hoop moment of inertia about its centre" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg.m2" min="1e-12" max="10000.0" start="0.0027436"/>
    </ScalarVariable>
    <ScalarVariable name="g" valueReference="5" description="Gravitational acceleration" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m/s2" min="0.001" max="1000.0" start="9.81"/>
    </ScalarVariable>
    <ScalarVariable name="k_p" valueReference="6" description="Proportional gain of the psi_dot controller" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m.s/rad" min="0.0" max="1000.0" start="0.05"/>
    </ScalarVariable>
    <ScalarVariable name="tau_max" valueReference="7" description="Motor torque limit (every control mode)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m" min="1e-9" max="10000.0" start="0.376"/>
    </ScalarVariable>
    <ScalarVariable name="K_t" valueReference="8" description="Motor torque constant, I_q = tau / K_t" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m/A" min="1e-6" max="100.0" start="0.025129727856615054"/>
    </ScalarVariable>
    <ScalarVariable name="contact_model" valueReference="19" description="0 the paper&apos;s model (rolling without slip; the run ends at the first landing), 1 slip, impacts and repeated jumps" causality="parameter" variability="fixed" initial="exact">
      <Integer min="0" max="1" start="1"/>
    </ScalarVariable>
    <ScalarVariable name="mu" valueReference="20" description="Coulomb friction coefficient between hoop and floor (contact_model = 1)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="0.0" max="10.0" start="0.4"/>
    </ScalarVariable>
    <ScalarVariable name="e_n" valueReference="21" description="Normal restitution at an impact (Stronge&apos;s, energetic), 0 plastic to 1 elastic" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="0.0" max="1.0" start="0.5"/>
    </ScalarVariable>
    <ScalarVariable name="v_bounce" valueReference="22" description="A rebound slower than this ends in contact, not another bounce" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m/s" min="1e-6" max="1.0" start="0.01"/>
    </ScalarVariable>
    <ScalarVariable name="vel_p_gain" valueReference="23" description="Driver velocity loop P gain (8192 ticks per turn), control_mode = 2" causality="parameter" variability="fixed" initial="exact">
      <Real unit="A/(tick/s)" min="0.0" max="1.0" start="0.0015260618784236476"/>
    </ScalarVariable>
    <ScalarVariable name="vel_i_gain" valueReference="24" description="Driver velocity loop I gain, control_mode = 2" causality="parameter" variability="fixed" initial="exact">
      <Real unit="A/tick" min="0.0" max="100.0" start="0.003815154696059118"/>
    </ScalarVariable>
    <ScalarVariable name="vel_limit" valueReference="25" description="Driver velocity limit (the current is clamped towards it), control_mode = 2" causality="parameter" variability="fixed" initial="exact">
      <Real unit="tick/s" min="0.001" max="10000000.0" start="300000.0"/>
    </ScalarVariable>
    <ScalarVariable name="iq_limit" valueReference="26" description="Driver current limit, control_mode = 2" causality="parameter" variability="fixed" initial="exact">
      <Real unit="A" min="1e-6" max="60.0" start="14.962358611496988"/>
    </ScalarVariable>
    <ScalarVariable name="vel_increment" valueReference="27" description="Driver velocity set-point ramp per 50 us period (0: none), control_mode = 2" causality="parameter" variability="fixed" initial="exact">
      <Real unit="tick" min="0.0" max="10000000.0" start="100.0"/>
    </ScalarVariable>
    <ScalarVariable name="observer_bw" valueReference="28" description="Driver velocity observer (PLL) bandwidth, control_mode = 2" causality="parameter" variability="fixed" initial="exact">
      <Real unit="rad/s" min="10.0" max="4000.0" start="350.0"/>
    </ScalarVariable>
    <ScalarVariable name="rtol" valueReference="9" description="Relative tolerance of the integrator" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="1e-14" max="0.01" start="1e-9"/>
    </ScalarVariable>
    <ScalarVariable name="h_max" valueReference="17" description="Largest internal integration step" causality="parameter" variability="fixed" initial="exact">
      <Real unit="s" min="1e-6" max="1.0" start="0.1"/>
    </ScalarVariable>
    <ScalarVariable name="max_steps" valueReference="18" description="Most integrator step attempts in one fmi2DoStep; when they run out the step ends early with fmi2Discard (fmi2LastSuccessfulTime says where)" causality="parameter" variability="fixed" initial="exact">
      <Integer min="1" max="100000000" start="1000000"/>
    </ScalarVariable>
    <ScalarVariable name="reference" valueReference="10" description="Source of psi_dot_ref: 0 the input psi_dot_ref, 1 the paper&apos;s vertical jump, 2 the paper&apos;s horizontal jump, 3 the table in reference_file" causality="parameter" variability="fixed" initial="exact">
      <Integer min="0" max="3" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="reference_file" valueReference="29" description="CSV file of a psi_dot reference table (rows time,psi_dot_ref, linear between rows, a repeated time a step: what `wheelbot simulate --reference-file` reads), used when reference = 3; read at fmi2ExitInitializationMode" causality="parameter" variability="fixed" initial="exact">
      <String start=""/>
    </ScalarVariable>
    <ScalarVariable name="control_mode" valueReference="11" description="0 torque from the input tau_cmd, 1 proportional on psi_dot (the paper&apos;s controller), 2 the driver&apos;s velocity mode (the Tinymovr&apos;s 20 kHz PI cascade, tau = K_t I_q)" causality="parameter" variability="fixed" initial="exact">
      <Integer min="0" max="2" start="1"/>
    </ScalarVariable>
    <ScalarVariable name="psi_dot_ref" valueReference="100" description="Reference for psi_dot (used when reference = 0)" causality="input" variability="continuous">
      <Real unit="rad/s" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="tau_cmd" valueReference="101" description="Torque set-point (used when control_mode = 0), clamped to tau_max" causality="input" variability="continuous">
      <Real unit="N.m" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="x" valueReference="200" description="Hoop centre, horizontal" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="y" valueReference="201" description="Hoop centre height above touching the ground" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="phi" valueReference="202" description="Hoop angle" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad"/>
    </ScalarVariable>
    <ScalarVariable name="theta" valueReference="203" description="Pendulum angle (0 hanging down)" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad"/>
    </ScalarVariable>
    <ScalarVariable name="psi" valueReference="204" description="Relative pendulum angle theta - phi (motor encoder)" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad"/>
    </ScalarVariable>
    <ScalarVariable name="x_dot" valueReference="205" description="Hoop centre velocity, horizontal" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s"/>
    </ScalarVariable>
    <ScalarVariable name="y_dot" valueReference="206" description="Hoop centre velocity, vertical" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s"/>
    </ScalarVariable>
    <ScalarVariable name="phi_dot" valueReference="207" description="Hoop angular velocity" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <ScalarVariable name="theta_dot" valueReference="208" description="Pendulum angular velocity" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <ScalarVariable name="psi_dot" valueReference="209" description="Relative pendulum angular velocity" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <ScalarVariable name="x_com" valueReference="210" description="Centre of mass, horizontal" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="y_com" valueReference="211" description="Centre of mass, vertical" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="tau" valueReference="212" description="Motor torque on the pendulum" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="I_q" valueReference="213" description="Motor current tau / K_t" causality="output" variability="continuous" initial="calculated">
      <Real unit="A"/>
    </ScalarVariable>
    <ScalarVariable name="lambda_1" valueReference="214" description="Friction force at the contact (0 in flight)" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <ScalarVariable name="lambda_2" valueReference="215" description="Normal force at the contact (0 in flight)" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <ScalarVariable name="energy" valueReference="216" description="Kinetic plus potential energy" causality="output" variability="continuous" initial="calculated">
      <Real unit="J"/>
    </ScalarVariable>
    <ScalarVariable name="motor_work" valueReference="217" description="Work of the motor, integral of tau psi_dot" causality="output" variability="continuous" initial="calculated">
      <Real unit="J"/>
    </ScalarVariable>
    <ScalarVariable name="psi_dot_target" valueReference="218" description="The psi_dot reference the controller tracks (0 in torque mode)" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <ScalarVariable name="liftoff_time" valueReference="219" description="Time of the first lift-off (exact, located as an event); -1 until then" causality="output" variability="discrete" initial="calculated">
      <Real unit="s"/>
    </ScalarVariable>
    <ScalarVariable name="landing_time" valueReference="220" description="Time of the first landing (with contact_model = 0 the run ends there); -1 until then" causality="output" variability="discrete" initial="calculated">
      <Real unit="s"/>
    </ScalarVariable>
    <ScalarVariable name="phase" valueReference="221" description="0 rolling, 1 slipping, 2 flight" causality="output" variability="discrete" initial="calculated">
      <Integer/>
    </ScalarVariable>
    <ScalarVariable name="jumps" valueReference="222" description="Number of lift-offs so far" causality="output" variability="discrete" initial="calculated">
      <Integer/>
    </ScalarVariable>
    <ScalarVariable name="hil" valueReference="12" description="1: the motor is the real Tinymovr driver on `hil_interface` (hardware in the loop); 0: simulated" causality="parameter" variability="fixed" initial="exact">
      <Integer min="0" max="1" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="hil_interface" valueReference="13" description="SocketCAN interface of the driver (e.g. can0); must be given when hil = 1" causality="parameter" variability="fixed" initial="exact">
      <String start=""/>
    </ScalarVariable>
    <ScalarVariable name="hil_node" valueReference="14" description="CAN node id of the driver" causality="parameter" variability="fixed" initial="exact">
      <Integer min="1" max="255" start="1"/>
    </ScalarVariable>
    <ScalarVariable name="hil_watchdog" valueReference="15" description="Watchdog timeout set in the driver: it goes IDLE when the host is silent this long" causality="parameter" variability="fixed" initial="exact">
      <Real unit="s" min="0.016384" max="536.86272" start="0.1"/>
    </ScalarVariable>
    <ScalarVariable name="hil_can_log" valueReference="16" description="File to write every CAN frame to, in candump log format (empty: none)" causality="parameter" variability="fixed" initial="exact">
      <String start=""/>
    </ScalarVariable>
    <ScalarVariable name="v_slip" valueReference="224" description="Contact-point velocity x_dot - R phi_dot on the ground (0 in flight)" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s"/>
    </ScalarVariable>
    <ScalarVariable name="friction_loss" valueReference="225" description="Work friction dissipated while slipping (never negative)" causality="output" variability="continuous" initial="calculated">
      <Real unit="J"/>
    </ScalarVariable>
    <ScalarVariable name="impact_loss" valueReference="226" description="Kinetic energy the impacts took (never negative)" causality="output" variability="continuous" initial="calculated">
      <Real unit="J"/>
    </ScalarVariable>
    <ScalarVariable name="landings" valueReference="227" description="Number of landings so far" causality="output" variability="discrete" initial="calculated">
      <Integer/>
    </ScalarVariable>
    <ScalarVariable name="measured" valueReference="223" description="1 when psi, psi_dot, I_q and tau are measured by the driver (hardware in the loop), 0 when simulated" causality="output" variability="discrete" initial="calculated">
      <Integer/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="28"/>
      <Unknown index="29"/>
      <Unknown index="30"/>
      <Unknown index="31"/>
      <Unknown index="32"/>
      <Unknown index="33"/>
      <Unknown index="34"/>
      <Unknown index="35"/>
      <Unknown index="36"/>
      <Unknown index="37"/>
      <Unknown index="38"/>
      <Unknown index="39"/>
      <Unknown index="40"/>
      <Unknown index="41"/>
      <Unknown index="42"/>
      <Unknown index="43"/>
      <Unknown index="44"/>
      <Unknown index="45"/>
      <Unknown index="46"/>
      <Unknown index="47"/>
      <Unknown index="48"/>
      <Unknown index="49"/>
      <Unknown index="50"/>
      <Unknown index="56"/>
      <Unknown index="57"/>
      <Unknown index="58"/>
      <Unknown index="59"/>
      <Unknown index="60"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="28"/>
      <Unknown index="29"/>
      <Unknown index="30"/>
      <Unknown index="31"/>
      <Unknown index="32"/>
      <Unknown index="33"/>
      <Unknown index="34"/>
      <Unknown index="35"/>
      <Unknown index="36"/>
      <Unknown index="37"/>
      <Unknown index="38"/>
      <Unknown index="39"/>
      <Unknown index="40"/>
      <Unknown index="41"/>
      <Unknown index="42"/>
      <Unknown index="43"/>
      <Unknown index="44"/>
      <Unknown index="45"/>
      <Unknown index="46"/>
      <Unknown index="47"/>
      <Unknown index="48"/>
      <Unknown index="49"/>
      <Unknown index="50"/>
      <Unknown index="56"/>
      <Unknown index="57"/>
      <Unknown index="58"/>
      <Unknown index="59"/>
      <Unknown index="60"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
