format: naograsp-calibration/1
frames: "T_torso_camera maps camera coordinates (m) to NAO torso coordinates: p_torso = scale * R * p_camera + t"
T_torso_camera:
  scale: 1.0004116931142892
  translation_m: [0.80015732057617261, -0.099918878845898382, 0.40015996642738699]
  rotation_quaternion_xyzw: [0.62344864563213853, 0.62346713113037466, -0.33366223295271003, -0.33357163692455044]
  rotation_rpy_rad: [-2.1589176313075735, 0.00010063146646930514, 1.570879825393273]
method_chain: [ltls, ceres]
accepted: true
pre_rotation: [2.2204460492503131e-16, 2.2204460492503131e-16, 1, -1, 0, 2.2204460492503131e-16, 0, -1, 2.2204460492503131e-16]
residuals:
  rms_m: 0.00012865897863619126
  max_m: 0.0002380786497881296
  inliers: 14
  per_point_m: [0.0002380786497881296, 0.00015822458134796567, 4.7584490990660967e-05, 8.3649688596178245e-05, 0.0001121045883490855, 6.8389612453855194e-05, 0.00012516269674403471, 0.0001113668851468307, 8.0784187347841672e-05, 6.0219590296453483e-05, 0.00016183034415720286, 0.000185983712131732, 7.3085982326168429e-05, 0.00013849164347807966]
rejected:
  []
std_dev:
  rotation_rad: [0.00015805588575107144, 0.00021112604228296403, 0.00018737623422159029]
  translation_m: [0.00011518233613662951, 0.00012973157386507702, 0.00014225328232029866]
  scale: 0.00014782842372302812
  sigma0: 0.056718761749794039
ltls:
  T_torso_camera:
    scale: 1.000402925391533
    translation_m: [0.80014965866488819, -0.099904175123307751, 0.40016151125059213]
    rotation_quaternion_xyzw: [0.62343890658426182, 0.62347812108837486, -0.3336621540616706, -0.33356937693387845]
    rotation_rpy_rad: [-2.1589213815875246, 8.9520226925595255e-05, 1.5709071278534958]
  iterations: 20
  converged: true
  rms_m: 0.00012859092723983473
  max_m: 0.00024115155750352541
umeyama:
  T_torso_camera:
    scale: 1.0004029253915321
    translation_m: [0.80014965866488785, -0.099904175123307792, 0.40016151125059163]
    rotation_quaternion_xyzw: [0.62343890658426182, 0.62347812108837475, -0.3336621540616706, -0.33356937693387856]
    rotation_rpy_rad: [-2.1589213815875241, 8.9520226925539744e-05, 1.5709071278534956]
  rms_m: 0.00012859092723986682
  max_m: 0.00024115155750370634
inputs: [calib/captures/joints.csv, calib/captures/capture_01.pcd, calib/captures/capture_02.pcd, calib/captures/capture_03.pcd, calib/captures/capture_04.pcd, calib/captures/capture_05.pcd, calib/captures/capture_06.pcd, calib/captures/capture_07.pcd, calib/captures/capture_08.pcd, calib/captures/capture_09.pcd, calib/captures/capture_10.pcd, calib/captures/capture_11.pcd, calib/captures/capture_12.pcd, calib/captures/capture_13.pcd, calib/captures/capture_14.pcd, calib/captures/capture_15.pcd]
captures:
  folder: calib/captures
  joints: calib/captures/joints.csv
  arm: right
  marker_offset_hand_m: [0.029999999999999999, 0, 0]
  marker_radius_m: 0.02
  marker_hsv: 40:80,120:255,40:255
  used: 14
  skipped: 1
  list:
    - file: capture_01.pcd
      line: 4
      used: true
      camera_m: [-0.14383272650860787, -0.064459757736941251, 0.76224046490827058]
      torso_m: [0.12974778641050611, -0.24385679585628511, 0.03066274751952737]
      marker_points: 580
      fit_rms_m: 0.0011834628142420101
      residual_m: 0.0002380786497881296
      rejected: false
    - file: capture_02.pcd
      line: 5
      used: true
      camera_m: [0.082182020872255249, -0.21306525183595859, 0.66869146370221277]
      torso_m: [0.12527043276004468, -0.017649280038578453, 0.206275922405183]
      marker_points: 799
      fit_rms_m: 0.0011068139858238677
      residual_m: 0.00015822458134796567
      rejected: false
    - file: capture_03.pcd
      line: 6
      used: true
      camera_m: [0.10813125565793576, -0.044698454421895108, 0.81518945367773188]
      torso_m: [0.096823377111990586, 0.0081922241830655641, -0.015070690459324444]
      marker_points: 504
      fit_rms_m: 0.0012342071240881809
      residual_m: 4.7584490990660967e-05
      rejected: false
    - file: capture_04.pcd
      line: 7
      used: true
      camera_m: [-0.13174384347717757, -0.21321953376937969, 0.62794520807894982]
      torso_m: [0.15914020837761572, -0.23177811073248741, 0.22903721988377768]
      marker_points: 925
      fit_rms_m: 0.00099403249856366816
      residual_m: 8.3649688596178245e-05
      rejected: false
    - file: capture_05.pcd
      line: 8
      used: true
      camera_m: [-0.0006389797302986832, -0.024834862766732767, 0.65762656944996245]
      torso_m: [0.23903719157624614, -0.10074831963445346, 0.055843022908129869]
      marker_points: 763
      fit_rms_m: 0.0010312308064282941
      residual_m: 0.0001121045883490855
      rejected: false
    - file: capture_06.pcd
      line: 9
      used: true
      camera_m: [-0.0096851578286972721, -0.15708953666373532, 0.58948571832544094]
      torso_m: [0.22237217976071708, -0.10972404286252069, 0.20372123186107102]
      marker_points: 1005
      fit_rms_m: 0.0010114294392895406
      residual_m: 6.8389612453855194e-05
      rejected: false
    - file: capture_07.pcd
      line: 10
      used: true
      camera_m: [-0.097993399654908608, -0.097064936142981811, 0.65554327601800344]
      torso_m: [0.20065266038932827, -0.1980926109305278, 0.11722342583631422]
      marker_points: 788
      fit_rms_m: 0.00098328702621968615
      residual_m: 0.00012516269674403471
      rejected: false
    - file: capture_08.pcd
      line: 11
      used: true
      camera_m: [-0.069572454154976232, 0.010906071970973357, 0.73841718423997416]
      torso_m: [0.19158258505299322, -0.1695705683767037, -0.018653421163044949]
      marker_points: 619
      fit_rms_m: 0.0010293206068976114
      residual_m: 0.0001113668851468307
      rejected: false
    - file: capture_09.pcd
      line: 12
      used: true
      camera_m: [-0.031483685179457419, -0.2373792705149721, 0.65717201544818027]
      torso_m: [0.12150225223428729, -0.13146246714225129, 0.23299340335496088]
      marker_points: 833
      fit_rms_m: 0.0010302677350766281
      residual_m: 8.0784187347841672e-05
      rejected: false
    - file: capture_10.pcd
      line: 13
      used: true
      camera_m: [0.079607312469513178, -0.09333544310805153, 0.65841674905655601]
      torso_m: [0.20028308995925917, -0.020319000727690974, 0.11239416973260177]
      marker_points: 793
      fit_rms_m: 0.00098355149491684366
      residual_m: 6.0219590296453483e-05
      rejected: false
    - file: capture_11.pcd
      line: 14
      used: true
      camera_m: [-0.21591313491361017, -0.13359367905629443, 0.72865079187347892]
      torso_m: [0.11953985166864682, -0.31616189543543932, 0.10700040509162306]
      marker_points: 667
      fit_rms_m: 0.001181913072671216
      residual_m: 0.00016183034415720286
      rejected: false
    - file: capture_12.pcd
      line: 15
      used: true
      camera_m: [-0.22362835802805645, -0.095472800032603486, 0.82345326996249901]
      torso_m: [0.061987260719962321, -0.32372031770801157, 0.022630806029983935]
      marker_points: 512
      fit_rms_m: 0.0012557236798589834
      residual_m: 0.000185983712131732
      rejected: false
    - file: capture_13.pcd
      line: 16
      used: true
      camera_m: [0.061490497489868137, -0.010212748172719993, 0.73030600915408894]
      torso_m: [0.18665051657304962, -0.038530829942950762, 0.0033742980664829532]
      marker_points: 642
      fit_rms_m: 0.0010909573052140522
      residual_m: 7.3085982326168429e-05
      rejected: false
    - file: capture_14.pcd
      line: 17
      used: true
      camera_m: [-0.11915093654018237, -0.032082025789688988, 0.69283046912640434]
      torso_m: [0.20575942333918892, -0.21912824790071767, 0.042236038446320609]
      marker_points: 719
      fit_rms_m: 0.0010396051498712969
      residual_m: 0.00013849164347807966
      rejected: false
    - file: capture_15.pcd
      line: 18
      used: false
      torso_m: [0.033572743801458055, -0.13100517495021083, 0.34249680754367651]
      reason: "marker not in view: the cloud has no valid point (in the crop box)"
settings:
  refine_with_ceres: true
  loss: huber
  loss_scale: 3
  depth_weights: true
  outlier_sigmas: 4
  accept_rms_m: 0.01
